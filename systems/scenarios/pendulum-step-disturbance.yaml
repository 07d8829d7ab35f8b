description: >
  Step disturbance on the pendulum: from t = 5 s an extra angular acceleration of
  0.5 rad/s^2 acts on the pole (added to the sinusoidal disturbance), removed at 12 s.
end: 20.0
events:
  - time: 5.0
    model: plant
    variable: disturbance
    action: bias
    value: 0.5
  - time: 12.0
    model: plant
    variable: disturbance
    action: reset
