name: pendulum-ffb
description: >
  Seed 001 Example 1: inverted pendulum tracking yd = (pi/30) sin t with the mixed
  feedforward/feedback (FFB) adaptive fuzzy controller (15 rules on xd, xd'),
  disturbance d = 0.1 sin 2t.
stop_time: 20.0
step_size: 0.001
algorithm: gauss-seidel
components:
  plant:
    fmu: InvertedPendulum
    parameters: {mc: 1.0, m: 0.1, l: 0.5, g: 9.8, angle0: pi/60, angular_velocity0: 0.0}
  reference:
    fmu: ReferenceGenerator
    parameters: {"amplitude[1]": pi/30, "omega[1]": 1.0}
  disturbance:
    fmu: ReferenceGenerator
    parameters: {"amplitude[1]": 0.1, "omega[1]": 2.0}
  controller:
    fmu: FFBController
    parameters: {gamma_f: 100.0, gamma_g: 1.0, psi: 1.0, rho2: 0.5, g_min: 0.5, "G0[1,1]": 1.5}
connections:
  - [plant.angle, "controller.x[1]"]
  - [plant.angular_velocity, "controller.x_dot[1]"]
  # the generator is unit-agnostic (unit "1"): an explicit identity transformation
  # states the unit of the command (SSP LinearTransformation replaces unit conversion)
  - {from: "reference.y[1]", to: "controller.xd[1]", factor: 1.0}
  - {from: "reference.dy[1]", to: "controller.xd_dot[1]", factor: 1.0}
  - {from: "reference.ddy[1]", to: "controller.xd_ddot[1]", factor: 1.0}
  - ["controller.u[1]", plant.force]
  - {from: "disturbance.y[1]", to: plant.disturbance, factor: 1.0}
design:
  recipe: pendulum_hinf
  component: controller
  plant: plant
  Lam: 2.0
  rho1: 0.5
  Q: 0.1
  amplitude: pi/30
  omega: 1.0
record: ["plant.*", "reference.y[1]", "reference.dy[1]", "disturbance.y[1]", "controller.*"]
metrics:
  rms_position_error:
    kind: rms
    variable: controller.e[1]
    start: 10.0
    end: 20.0
    unit: rad
    description: RMS of the angle tracking error xd - x over [10 s, 20 s]
  max_abs_control:
    kind: max_abs
    variable: controller.u[1]
    unit: N
    description: largest |u| over the run
  max_abs_angle:
    kind: max_abs
    variable: plant.angle
    unit: rad
    description: largest |x1| over the run (boundedness)
  max_theta_f_norm:
    kind: max
    variable: controller.theta_f_norm
    unit: "1"
    description: largest sqrt tr(theta_f^T theta_f)
  min_g_hat:
    kind: min
    variable: controller.g_hat_min_eig
    unit: "1"
    description: smallest lambda_min(G_hat) over the run
plots:
  - file: fig3_tracking.png
    title: "Seed 001 Fig. 3: pendulum tracking with the FFB controller"
    panels:
      - ylabel: "angle (rad)"
        series:
          - {var: plant.angle, label: "x1 (actual)"}
          - {var: "reference.y[1]", label: "xd (desired)", style: "--"}
      - ylabel: "angular velocity (rad/s)"
        series:
          - {var: plant.angular_velocity, label: "x2 (actual)"}
          - {var: "reference.dy[1]", label: "xd' (desired)", style: "--"}
  - file: control_split.png
    title: "FFB control and its parts"
    panels:
      - ylabel: "force (N)"
        series:
          - {var: "controller.u[1]", label: u}
          - {var: "controller.u_ff[1]", label: "feedforward"}
          - {var: "controller.u_hinf[1]", label: "H-infinity"}
          - {var: "controller.u_damp[1]", label: "damper"}
  - file: fig4_ffb_vs_fb.png
    title: "Seed 001 Fig. 4: position error, FFB against FB"
    compare_with: pendulum-fb
    panels:
      - ylabel: "e = xd - x1 (rad)"
        rms_window: [10.0, 20.0]
        series:
          - {var: "controller.e[1]", label: FFB}
      - ylabel: "e = xd - x1 (rad), [10, 20] s"
        xlim: [10.0, 20.0]
        rms_window: [10.0, 20.0]
        series:
          - {var: "controller.e[1]", label: FFB}
