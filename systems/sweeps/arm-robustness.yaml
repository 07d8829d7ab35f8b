description: >
  Seed 001 Example 2 robustness: the arm's five dynamic parameters and its viscous,
  Coulomb and Stribeck friction drawn within +-15 % of nominal (Latin hypercube, 100
  points), FFB and FB on the same points, controller gains kept at their nominal design.
systems: [twolink-ffb, twolink-fb]
params:
  plant.p1: -15%:15%
  plant.p2: -15%:15%
  plant.p3: -15%:15%
  plant.p4: -15%:15%
  plant.p5: -15%:15%
  plant.Fv[1]: -15%:15%
  plant.Fv[2]: -15%:15%
  plant.Fc[1]: -15%:15%
  plant.Fc[2]: -15%:15%
  plant.Fs[1]: -15%:15%
  plant.Fs[2]: -15%:15%
sample: lhs
samples: 100
sample_seed: 2026
stop: 10.0
record_decimation: 10
metrics:
  rms_e1_5_10:
    kind: rms
    variable: controller.e[1]
    start: 5.0
    end: 10.0
    unit: rad
    description: RMS tracking error of joint 1 over [5 s, 10 s]
  rms_e2_5_10:
    kind: rms
    variable: controller.e[2]
    start: 5.0
    end: 10.0
    unit: rad
    description: RMS tracking error of joint 2 over [5 s, 10 s]
plot_metrics: [rms_e1_5_10, rms_e2_5_10]
