name: twolink-tsffa-thm3
description: >
  Seed 000 Theorem 3 on the two-link arm: TS feed-forward fuzzy approximator (3 rules over qd, chi_bar = [1; qd; qd'; qd''], Theta 6 x 7) with the sign term of (20), eta = 5.5 N m (no boundary layer): 1.1 x the bound sup |wa_i| = 4.98 / 3.22 N m that the proof of Theorem 3 names, wa = W_uf - w (the minimax TS FFA approximation error of the feed-forward torque plus the friction at the actual q', from Theorem 1's run over [1, 20] s; systems/designs.py theorem3_wa_bound).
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
    fmu: TSFFAController
    parameters: {theorem: 3, phi: 0.0, eta: 5.5}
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
  max_theta_norm:
    kind: max
    variable: controller.theta_norm
    unit: "1"
    description: largest sqrt tr(Theta^T Theta)
plots:
  - file: fig5_positions.png
    title: "TS FFA Theorem 3: link positions (seed 001 Fig. 5)"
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
    title: "TS FFA Theorem 3: link velocities (seed 001 Fig. 6)"
    panels:
      - ylabel: "q1' (rad/s)"
        series:
          - {var: "plant.q_dot_true[1]", label: "q1'"}
          - {var: "reference.dy[1]", label: "qd1'", style: "--"}
      - ylabel: "q2' (rad/s)"
        series:
          - {var: "plant.q_dot_true[2]", label: "q2'"}
          - {var: "reference.dy[2]", label: "qd2'", style: "--"}
  - file: control_split.png
    title: "TS FFA, Theorem 3: control effort split"
    panels:
      - ylabel: "joint 1 (N m)"
        series:
          - {var: "controller.u_ff[1]", label: "TS FFA"}
          - {var: "controller.u_hinf[1]", label: "H-infinity"}
          - {var: "controller.u_damp[1]", label: "damper"}
          - {var: "controller.u_robust[1]", label: "Theorem 2/3 term"}
      - ylabel: "joint 2 (N m)"
        series:
          - {var: "controller.u_ff[2]", label: "TS FFA"}
          - {var: "controller.u_hinf[2]", label: "H-infinity"}
          - {var: "controller.u_damp[2]", label: "damper"}
          - {var: "controller.u_robust[2]", label: "Theorem 2/3 term"}
  - file: errors.png
    title: "TS FFA, Theorem 3: tracking errors"
    panels:
      - ylabel: "e (rad)"
        series:
          - {var: "controller.e[1]", label: "e1"}
          - {var: "controller.e[2]", label: "e2"}
