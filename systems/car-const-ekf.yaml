extends: bases/car
name: car-const-ekf
description: >
  Seed 002: LABMATE car tracking a unicycle reference (ur = 1 m/s, vr = 0) from the pose (-3, 2, 5.68) with constant gains k = 5 (65) and the EKF.
components:
  kinematic:
    parameters: {gain_mode: 1}
