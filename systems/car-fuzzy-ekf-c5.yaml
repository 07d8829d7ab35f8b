extends: bases/car
name: car-fuzzy-ekf-c5
description: >
  Seed 002 at the printed torque adaptation gain C = 5 I (labelled variant of car-fuzzy-ekf): fuzzy gains and the EKF from the substituted pose (-3, 2, 5.68), base step 1e-5 s (plant, sensors, torque law with the adaptation stepped on the newest signals, adapt_newest = 1), EKF at 1e-4 s, kinematic law at 1 ms. Measured: at a base step of 2.5e-5 s this loop with sensor noise diverges within 0.03 s (within 0.01 s with the sensors sampled at 1e-4 s); 20 s take about 200 s of wall time.
step_size: 1.0e-05
components:
  ekf:
    decimation: 10
  kinematic:
    decimation: 100
  torque:
    parameters: {C: 5.0, adapt_newest: 1}
record_decimation: 100
plots:
- file: fig4_path.png
  title: 'Seed 002 Fig. 4: path of the car and of the reference (x-y plane)'
  panels:
  - ylabel: y (m)
    xlabel: x (m)
    aspect: equal
    series:
    - {var: 'plant.pose[2]', x: 'plant.pose[1]', label: car}
    - {var: 'reference.qr[2]', x: 'reference.qr[1]', label: reference, style: --}
- file: fig5_errors.png
  title: 'Seed 002 Fig. 5: longitudinal and lateral errors'
  panels:
  - ylabel: ex (m)
    series:
    - {var: 'kinematic.e[1]', label: ex}
  - ylabel: ey (m)
    series:
    - {var: 'kinematic.e[2]', label: ey}
- file: fig6_torques.png
  title: 'Seed 002 Fig. 6: wheel torques'
  panels:
  - ylabel: tau (N m)
    series:
    - {var: 'torque.tau[1]', label: tau_r}
    - {var: 'torque.tau[2]', label: tau_l}
- file: fig8_p_hat.png
  title: 'Seed 002 Fig. 8: adapted dynamic parameters p_hat'
  panels:
  - ylabel: p_hat
    series:
    - {var: 'torque.p_hat[1]', label: p1}
    - {var: 'torque.p_hat[2]', label: p2}
    - {var: 'torque.p_hat[3]', label: p3}
- file: fig8_p_hat_ekf_vs_dead_reckoning.png
  title: 'Seed 002 Fig. 8: p_hat with the EKF and with dead reckoning'
  compare_with: car-fuzzy-noekf-c5
  panels:
  - ylabel: p_hat[1]
    series:
    - {var: 'torque.p_hat[1]', label: with EKF}
  - ylabel: p_hat[3]
    series:
    - {var: 'torque.p_hat[3]', label: with EKF}
