extends: bases/car
name: car-fuzzy-ekf
description: >
  Seed 002: LABMATE car tracking a unicycle reference (ur = 1 m/s, vr = 0) from the pose (-3, 2, 5.68) with fuzzy-scheduled gains and the EKF.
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
  compare_with: car-fuzzy-noekf
  panels:
  - ylabel: p_hat[1]
    series:
    - {var: 'torque.p_hat[1]', label: with EKF}
  - ylabel: p_hat[3]
    series:
    - {var: 'torque.p_hat[3]', label: with EKF}
