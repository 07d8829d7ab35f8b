description: >
  Seed 002 Fig. 7: a lateral slip every 5 s. The plant's slip input (world-y velocity)
  is overridden to 1 m/s for 0.1 s at 5, 10 and 15 s: a 0.1 m step in y each time.
end: 20.0
defaults:
  model: plant
  variable: slip
events:
  - {time: 5.0, action: override, value: 1.0}
  - {time: 5.1, action: reset}
  - {time: 10.0, action: override, value: 1.0}
  - {time: 10.1, action: reset}
  - {time: 15.0, action: override, value: 1.0}
  - {time: 15.1, action: reset}
