extends: bases/car
name: car-fuzzy-raw
description: >
  Seed 002: LABMATE car tracking a unicycle reference (ur = 1 m/s, vr = 0) from the pose (-3, 2, 5.68) with fuzzy-scheduled gains fed back the raw sensor measurements (no EKF, no dead reckoning).
connections:
  - ["sensors.z[1]", "kinematic.q[1]"]
  - ["sensors.z[2]", "kinematic.q[2]"]
  - ["sensors.z[3]", "kinematic.q[3]"]
