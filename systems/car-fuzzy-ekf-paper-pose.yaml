extends: bases/car
name: car-fuzzy-ekf-paper-pose
description: >
  Seed 002 at the printed initial pose (-30, 20, 5.68) (the text extraction writes decimal points as ":", so this is the printed value, not a garbled (-3, 2)), fuzzy gains and the EKF, at the paper's T = 1e-4 s. Measured: the sampled loop leaves the plant's range at 0.167 s (wheel speeds past 1e4 rad/s) with C = 1e-3, at 0.2 ms with the printed C = 5; the other car scenarios start from the substituted (-3, 2, 5.68).
components:
  plant:
    parameters: {'pose0[1]': -30.0, 'pose0[2]': 20.0}
  sensors:
    parameters: {'pose0[1]': -30.0, 'pose0[2]': 20.0}
  ekf:
    parameters: {'pose0[1]': -30.0, 'pose0[2]': 20.0}
