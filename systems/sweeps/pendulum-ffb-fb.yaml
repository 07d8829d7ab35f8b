description: >
  Seed 001 Example 1, Fig. 4 (FFB against FB) as a distribution: the values the paper
  does not print legibly (everything but the 15 rules) drawn at random, FFB and FB on the
  same points, the residual error over two windows. K[1,1] around its design (17.05),
  G0 = G_hat(0), the adaptation gain gamma_f, the initial angle and the disturbance
  amplitude (0.1 in the default run); 20 points of 20 s (the study's cost on a shared
  2-core machine; --samples and --stop widen it). rho2 is not drawn: it is the FFB's damper level and
  setting it would switch a damper on in the FB baseline, which has none.
systems: [pendulum-ffb, pendulum-fb]
params:
  controller.K[1,1]: "10:20"
  controller.G0[1,1]: "1:2"
  controller.gamma_f: "10:100"
  plant.angle0: "0:0.2"
  disturbance.amplitude[1]: "0:0.2"
sample: random
samples: 20
sample_seed: 2028
stop: 20.0
record_decimation: 10
metrics:
  rms_e_10_20:
    kind: rms
    variable: controller.e[1]
    start: 10.0
    end: 20.0
    unit: rad
    description: RMS of the angle error xd - x over [10 s, 20 s] (the default run's window)
  rms_e_15_20:
    kind: rms
    variable: controller.e[1]
    start: 15.0
    end: 20.0
    unit: rad
    description: RMS of the angle error xd - x over [15 s, 20 s]
plot_metrics: [rms_e_10_20, rms_e_15_20]
