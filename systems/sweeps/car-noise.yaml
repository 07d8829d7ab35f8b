description: >
  Seed 002 sensor-noise study: four feedback variants of the car (fuzzy gains with the
  EKF, with dead reckoning, with the raw sensors; constant gains with the EKF), each with
  50 noise seeds of the encoders, compass and position sensor. 10 s runs: the car settles
  within 1.5 s, so [5, 10] s is the steady state the noise acts on.
systems: [car-fuzzy-ekf, car-fuzzy-noekf, car-fuzzy-raw, car-const-ekf]
seeds: 1..50
seed_params: [sensors.seed]
stop: 10.0
metrics:
  true_rms_ey_5_10:
    kind: rms
    variable: "-sin(plant.pose[3])*(reference.qr[1]-plant.pose[1]) + cos(plant.pose[3])*(reference.qr[2]-plant.pose[2])"
    start: 5.0
    end: 10.0
    unit: m
    description: RMS of the true lateral error over [5, 10] s
  true_rms_ex_5_10:
    kind: rms
    variable: "cos(plant.pose[3])*(reference.qr[1]-plant.pose[1]) + sin(plant.pose[3])*(reference.qr[2]-plant.pose[2])"
    start: 5.0
    end: 10.0
    unit: m
    description: RMS of the true longitudinal error over [5, 10] s
  p_hat1_std_5_10:
    kind: std
    variable: torque.p_hat[1]
    start: 5.0
    end: 10.0
    unit: "1"
    description: standard deviation of p_hat[1] over [5, 10] s
plot_metrics: [true_rms_ey_5_10, true_rms_ex_5_10, settling_time_0p2, p_hat1_std_5_10]
