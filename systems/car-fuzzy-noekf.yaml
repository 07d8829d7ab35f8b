extends: bases/car
name: car-fuzzy-noekf
description: >
  Seed 002: LABMATE car tracking a unicycle reference (ur = 1 m/s, vr = 0) from the pose (-3, 2, 5.68) with fuzzy-scheduled gains and encoder dead reckoning (no EKF).
connections:
  - ["sensors.dr_pose[1]", "kinematic.q[1]"]
  - ["sensors.dr_pose[2]", "kinematic.q[2]"]
  - ["sensors.dr_pose[3]", "kinematic.q[3]"]
