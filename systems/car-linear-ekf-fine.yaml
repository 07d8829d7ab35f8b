extends: bases/car
name: car-linear-ekf-fine
description: >
  Seed 002 linear gains (66) with the EKF (labelled variant of car-linear-ekf, which leaves the plant's range at 0.047 s when sampled at 1e-4 s): base step 2.5e-5 s for plant, sensors and torque law with the adaptation stepped on the newest signals (adapt_newest = 1), EKF at 1e-4 s, kinematic law at 1 ms, as in car-linear-ekf otherwise.
step_size: 2.5e-05
components:
  ekf:
    decimation: 4
  kinematic:
    decimation: 40
    parameters: {gain_mode: 2}
  torque:
    parameters: {adapt_newest: 1}
record_decimation: 40
