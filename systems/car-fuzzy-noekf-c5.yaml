extends: bases/car
name: car-fuzzy-noekf-c5
description: >
  Seed 002 at the printed torque adaptation gain C = 5 I (labelled variant of car-fuzzy-noekf): fuzzy gains and encoder dead reckoning from the substituted pose (-3, 2, 5.68), base step 1e-5 s (plant, sensors, torque law with the adaptation stepped on the newest signals, adapt_newest = 1), EKF at 1e-4 s, kinematic law at 1 ms. Measured: at a base step of 2.5e-5 s this loop with sensor noise diverges within 0.03 s (within 0.01 s with the sensors sampled at 1e-4 s); 20 s take about 200 s of wall time.
step_size: 1.0e-05
components:
  ekf:
    decimation: 10
  kinematic:
    decimation: 100
  torque:
    parameters: {C: 5.0, adapt_newest: 1}
connections:
  - ["sensors.dr_pose[1]", "kinematic.q[1]"]
  - ["sensors.dr_pose[2]", "kinematic.q[2]"]
  - ["sensors.dr_pose[3]", "kinematic.q[3]"]
record_decimation: 100
