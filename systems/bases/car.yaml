# Seed 002 base of the car systems: plant, sensors, EKF, unicycle reference, kinematic and
# torque controllers, connections, recording, metrics and the plots every car system shares.
# Each car-*.yaml extends it and states only what differs (connections replace the base's
# connection to the same input).
stop_time: 20.0
step_size: 0.0001
algorithm: gauss-seidel
components:
  plant:
    fmu: DiffDriveCar
    parameters: {'pose0[1]': -3.0, 'pose0[2]': 2.0, 'pose0[3]': 5.68}
  sensors:
    fmu: CarSensors
    parameters: {'pose0[1]': -3.0, 'pose0[2]': 2.0, 'pose0[3]': 5.68, seed: 11}
  ekf:
    fmu: CarEKF
    parameters: {'pose0[1]': -3.0, 'pose0[2]': 2.0, 'pose0[3]': 5.68}
  reference:
    fmu: UnicycleReference
    parameters: {'pose0[3]': 3.48, ur: 1.0, vr: 0.0}
  kinematic:
    fmu: CarKinematicController
    decimation: 10
    parameters: {gain_mode: 0}
  torque:
    fmu: CarTorqueController
    decimation: 1
    parameters: {C: 0.001}
connections:
  - ["plant.pose[1]", "sensors.pose[1]"]
  - ["ekf.pose_hat[1]", "kinematic.q[1]"]
  - ["reference.qr[1]", "kinematic.qr[1]"]
  - ["kinematic.e[1]", "torque.e[1]"]
  - ["kinematic.gains[1]", "torque.gains[1]"]
  - ["sensors.z[1]", "ekf.z[1]"]
  - ["plant.pose[2]", "sensors.pose[2]"]
  - ["ekf.pose_hat[2]", "kinematic.q[2]"]
  - ["reference.qr[2]", "kinematic.qr[2]"]
  - ["kinematic.e[2]", "torque.e[2]"]
  - ["kinematic.gains[2]", "torque.gains[2]"]
  - ["sensors.z[2]", "ekf.z[2]"]
  - ["plant.pose[3]", "sensors.pose[3]"]
  - ["ekf.pose_hat[3]", "kinematic.q[3]"]
  - ["reference.qr[3]", "kinematic.qr[3]"]
  - ["kinematic.e[3]", "torque.e[3]"]
  - ["kinematic.gains[3]", "torque.gains[3]"]
  - ["sensors.z[3]", "ekf.z[3]"]
  - ["plant.eta[1]", "sensors.eta[1]"]
  - ["sensors.eta_meas[1]", "torque.eta[1]"]
  - ["kinematic.eta_c[1]", "torque.eta_c[1]"]
  - ["torque.tau[1]", "plant.tau[1]"]
  - ["plant.eta[2]", "sensors.eta[2]"]
  - ["sensors.eta_meas[2]", "torque.eta[2]"]
  - ["kinematic.eta_c[2]", "torque.eta_c[2]"]
  - ["torque.tau[2]", "plant.tau[2]"]
  - [sensors.u_meas, ekf.u_meas]
  - [sensors.w_meas, ekf.w_meas]
  - [reference.u_ref, kinematic.ur]
  - [reference.v_ref, kinematic.vr]
record: [plant.*, reference.qr*, kinematic.e*, kinematic.gains*, kinematic.a_hat, kinematic.b_hat, torque.*, ekf.pose_hat*, sensors.dr_pose*]
record_decimation: 10
metrics:
  rms_ex_0_8: {kind: rms, variable: 'kinematic.e[1]', start: 0.0, end: 8.0, unit: m, description: 'RMS longitudinal error
      over [0, 8] s'}
  rms_ey_0_8: {kind: rms, variable: 'kinematic.e[2]', start: 0.0, end: 8.0, unit: m, description: 'RMS lateral error over
      [0, 8] s'}
  rms_ex_steady: {kind: rms, variable: 'kinematic.e[1]', start: 15.0, end: 20.0, unit: m, description: 'RMS longitudinal error
      over [15, 20] s'}
  rms_ey_steady: {kind: rms, variable: 'kinematic.e[2]', start: 15.0, end: 20.0, unit: m, description: 'RMS lateral error
      over [15, 20] s'}
  max_abs_tau_r: {kind: max_abs, variable: 'torque.tau[1]', unit: N.m, description: largest |tau_r|}
  true_rms_ex_0_8: {kind: rms, variable: 'cos(plant.pose[3])*(reference.qr[1]-plant.pose[1]) + sin(plant.pose[3])*(reference.qr[2]-plant.pose[2])',
    start: 0.0, end: 8.0, unit: m, description: 'RMS of the true longitudinal error over [0, 8] s (plant pose against the
      reference, whatever pose is fed back)'}
  true_rms_ey_0_8: {kind: rms, variable: '-sin(plant.pose[3])*(reference.qr[1]-plant.pose[1]) + cos(plant.pose[3])*(reference.qr[2]-plant.pose[2])',
    start: 0.0, end: 8.0, unit: m, description: 'RMS of the true lateral error over [0, 8] s (plant pose against the reference,
      whatever pose is fed back)'}
  true_rms_ex_steady: {kind: rms, variable: 'cos(plant.pose[3])*(reference.qr[1]-plant.pose[1]) + sin(plant.pose[3])*(reference.qr[2]-plant.pose[2])',
    start: 15.0, end: 20.0, unit: m, description: 'RMS of the true longitudinal error over [15, 20] s (plant pose against
      the reference, whatever pose is fed back)'}
  true_rms_ey_steady: {kind: rms, variable: '-sin(plant.pose[3])*(reference.qr[1]-plant.pose[1]) + cos(plant.pose[3])*(reference.qr[2]-plant.pose[2])',
    start: 15.0, end: 20.0, unit: m, description: 'RMS of the true lateral error over [15, 20] s (plant pose against the reference,
      whatever pose is fed back)'}
  settling_time_0p2: {kind: settle, variable: 'sqrt((cos(plant.pose[3])*(reference.qr[1]-plant.pose[1]) + sin(plant.pose[3])*(reference.qr[2]-plant.pose[2]))**2
      + (-sin(plant.pose[3])*(reference.qr[1]-plant.pose[1]) + cos(plant.pose[3])*(reference.qr[2]-plant.pose[2]))**2)', threshold: 0.2,
    unit: s, description: time from which the true position error stays below 0.2 m}
  p_hat1_std_5_20: {kind: std, variable: 'torque.p_hat[1]', start: 5.0, end: 20.0, unit: '1', description: 'standard deviation
      of p_hat[1] over [5, 20] s (how much the estimate varies)'}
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
