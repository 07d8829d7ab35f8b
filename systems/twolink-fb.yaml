name: twolink-fb
description: >
  Seed 001 Example 2 with the FB baseline (81 rules over q1, q2, q1', q2', no damper).
stop_time: 20.0
step_size: 0.001
algorithm: gauss-seidel
components:
  plant:
    fmu: TwoLinkArm
    parameters: {"q0[1]": 0.5, "q0[2]": 0.5, noise_std: 2.0e-4, noise_rate_std: 2.0e-3, seed: 7}
  reference:
    fmu: ReferenceGenerator
    parameters: {"amplitude[1]": 1.0, "amplitude[2]": 1.0, "omega[1]": 1.0, "omega[2]": 1.0, "phase[2]": pi/2}
  controller:
    fmu: ArmFBController
    parameters: {}
connections:
  - ["plant.q[1]", "controller.x[1]"]
  - ["plant.q[2]", "controller.x[2]"]
  - ["plant.q_dot[1]", "controller.x_dot[1]"]
  - ["plant.q_dot[2]", "controller.x_dot[2]"]
  - {from: "reference.y[1]", to: "controller.xd[1]", factor: 1.0}
  - {from: "reference.y[2]", to: "controller.xd[2]", factor: 1.0}
  - {from: "reference.dy[1]", to: "controller.xd_dot[1]", factor: 1.0}
  - {from: "reference.dy[2]", to: "controller.xd_dot[2]", factor: 1.0}
  - {from: "reference.ddy[1]", to: "controller.xd_ddot[1]", factor: 1.0}
  - {from: "reference.ddy[2]", to: "controller.xd_ddot[2]", factor: 1.0}
  - ["controller.u[1]", "plant.tau[1]"]
  - ["controller.u[2]", "plant.tau[2]"]
design:
  recipe: arm_hinf
  component: controller
  plant: plant
  Lam: 3.0
  rho1: 1.0
  Q: 0.1
record: ["plant.q_true*", "plant.q_dot_true*", "plant.q[*", "reference.y*", "reference.dy*", "controller.*"]
metrics:
  rms_error_q1:
    kind: rms
    variable: controller.e[1]
    start: 10.0
    end: 20.0
    unit: rad
    description: RMS tracking error of joint 1 over [10 s, 20 s]
  rms_error_q2:
    kind: rms
    variable: controller.e[2]
    start: 10.0
    end: 20.0
    unit: rad
    description: RMS tracking error of joint 2 over [10 s, 20 s]
  final_rms_error_q1:
    kind: rms
    variable: controller.e[1]
    start: 18.0
    end: 20.0
    unit: rad
    description: RMS error of joint 1 over the last 2 s
  final_rms_error_q2:
    kind: rms
    variable: controller.e[2]
    start: 18.0
    end: 20.0
    unit: rad
    description: RMS error of joint 2 over the last 2 s
  max_abs_tau1:
    kind: max_abs
    variable: controller.u[1]
    unit: N.m
    description: largest |tau1|
  max_abs_tau2:
    kind: max_abs
    variable: controller.u[2]
    unit: N.m
    description: largest |tau2|
  min_g_hat:
    kind: min
    variable: controller.g_hat_min_eig
    unit: "1"
    description: smallest lambda_min(G_hat) over the run
  max_theta_f_norm:
    kind: max
    variable: controller.theta_f_norm
    unit: "1"
    description: largest sqrt tr(theta_f^T theta_f)
  max_theta_g_norm:
    kind: max
    variable: controller.theta_g_norm
    unit: "1"
    description: largest sqrt tr(theta_g^T theta_g)
plots:
  - file: fig5_positions.png
    title: "FB: link positions (seed 001 Fig. 5)"
    panels:
      - ylabel: "q1 (rad)"
        series:
          - {var: "plant.q_true[1]", label: "q1"}
          - {var: "reference.y[1]", label: "qd1", style: "--"}
      - ylabel: "q2 (rad)"
        series:
          - {var: "plant.q_true[2]", label: "q2"}
          - {var: "reference.y[2]", label: "qd2", style: "--"}
  - file: fig6_velocities.png
    title: "FB: link velocities (seed 001 Fig. 6)"
    panels:
      - ylabel: "q1' (rad/s)"
        series:
          - {var: "plant.q_dot_true[1]", label: "q1'"}
          - {var: "reference.dy[1]", label: "qd1'", style: "--"}
      - ylabel: "q2' (rad/s)"
        series:
          - {var: "plant.q_dot_true[2]", label: "q2'"}
          - {var: "reference.dy[2]", label: "qd2'", style: "--"}
  - file: fig7_torques_gmin.png
    title: "FB: torques and lambda_min(G_hat) (seed 001 Fig. 7)"
    panels:
      - ylabel: "torque (N m)"
        series:
          - {var: "controller.u[1]", label: "tau1"}
          - {var: "controller.u[2]", label: "tau2"}
      - ylabel: "lambda_min(G_hat)"
        series:
          - {var: controller.g_hat_min_eig, label: "lambda_min(G_hat)"}
  - file: fig8_control_split.png
    title: "FB: control effort split (seed 001 Fig. 8)"
    panels:
      - ylabel: "joint 1 (N m)"
        series:
          - {var: "controller.u_ff[1]", label: "feedforward"}
          - {var: "controller.u_hinf[1]", label: "H-infinity"}
          - {var: "controller.u_damp[1]", label: "damper"}
      - ylabel: "joint 2 (N m)"
        series:
          - {var: "controller.u_ff[2]", label: "feedforward"}
          - {var: "controller.u_hinf[2]", label: "H-infinity"}
          - {var: "controller.u_damp[2]", label: "damper"}
