description: >
  Seed 002 sensor-noise study: four feedback variants of the car (fuzzy gains with the
  EKF, with dead reckoning, with the raw sensors; constant gains with the EKF), each with
  50 noise seeds of the encoders, compass and position sensor.
systems: [car-fuzzy-ekf, car-fuzzy-noekf, car-fuzzy-raw, car-const-ekf]
seeds: 1..50
seed_params: [sensors.seed]
plot_metrics: [true_rms_ey_steady, true_rms_ex_steady, true_rms_ey_0_8, p_hat1_std_5_20]
