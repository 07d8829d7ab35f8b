name: coop-robots
description: >
  Seed 000 Theorem 4: two planar 3-link robots carry one object along
  q1d = [1 + 0.25 cos t, 1 + 0.25 sin t, 0.25] while squeezing it with 40 N; TS FFA
  motion/force controller (8 rules, Theta 72 x 10), gains from LMI (39).
stop_time: 10.0
step_size: 0.001
algorithm: gauss-seidel
components:
  plant:
    fmu: CooperativeRobots
    parameters: {"q1_0[1]": 1.2, "q1_0[2]": 0.95, "q1_0[3]": 0.2}
  reference:
    fmu: ObjectReference
    parameters: {squeeze: 40.0}
  controller:
    fmu: MotionForceController
    parameters: {gamma: 100.0, kf: 1.0, eta1: 10.0, eta2: 10.0, rho: 1.0}
connections:
  - ["plant.q1[1]", "controller.q1[1]"]
  - ["plant.q1_dot[1]", "controller.q1_dot[1]"]
  - {from: "reference.q1d[1]", to: "controller.q1d[1]", factor: 1.0}
  - {from: "reference.q1d_dot[1]", to: "controller.q1d_dot[1]", factor: 1.0}
  - {from: "reference.q1d_ddot[1]", to: "controller.q1d_ddot[1]", factor: 1.0}
  - ["plant.q1[2]", "controller.q1[2]"]
  - ["plant.q1_dot[2]", "controller.q1_dot[2]"]
  - {from: "reference.q1d[2]", to: "controller.q1d[2]", factor: 1.0}
  - {from: "reference.q1d_dot[2]", to: "controller.q1d_dot[2]", factor: 1.0}
  - {from: "reference.q1d_ddot[2]", to: "controller.q1d_ddot[2]", factor: 1.0}
  - ["plant.q1[3]", "controller.q1[3]"]
  - ["plant.q1_dot[3]", "controller.q1_dot[3]"]
  - {from: "reference.q1d[3]", to: "controller.q1d[3]", factor: 1.0}
  - {from: "reference.q1d_dot[3]", to: "controller.q1d_dot[3]", factor: 1.0}
  - {from: "reference.q1d_ddot[3]", to: "controller.q1d_ddot[3]", factor: 1.0}
  - ["plant.theta[1]", "controller.theta[1]"]
  - ["plant.lambda_I[1]", "controller.lambda_I[1]"]
  - ["controller.tau[1]", "plant.tau[1]"]
  - ["plant.theta[2]", "controller.theta[2]"]
  - ["plant.lambda_I[2]", "controller.lambda_I[2]"]
  - ["controller.tau[2]", "plant.tau[2]"]
  - ["plant.theta[3]", "controller.theta[3]"]
  - ["plant.lambda_I[3]", "controller.lambda_I[3]"]
  - ["controller.tau[3]", "plant.tau[3]"]
  - ["plant.theta[4]", "controller.theta[4]"]
  - ["plant.lambda_I[4]", "controller.lambda_I[4]"]
  - ["controller.tau[4]", "plant.tau[4]"]
  - ["plant.theta[5]", "controller.theta[5]"]
  - ["plant.lambda_I[5]", "controller.lambda_I[5]"]
  - ["controller.tau[5]", "plant.tau[5]"]
  - ["plant.theta[6]", "controller.theta[6]"]
  - ["plant.lambda_I[6]", "controller.lambda_I[6]"]
  - ["controller.tau[6]", "plant.tau[6]"]
  - ["reference.squeeze_force", "controller.squeeze"]
design:
  recipe: coop_motion_force
  component: controller
  plant: plant
  Lam: 5.0
  rho: 1.0
  Q: 1.0
record: ["plant.q1*", "plant.lambda_I*", "plant.lambda_c*", "plant.residual", "plant.theta[*", "reference.q1d[*", "controller.*"]
metrics:
  initial_motion_error:
    kind: max_abs
    variable: controller.em[1]
    start: 0.0
    end: 0.0
    unit: m
    description: "|x_d - x| at t = 0"
  rms_em_x_last_half:
    kind: rms
    variable: controller.em[1]
    start: 5.0
    end: 10.0
    unit: m
    description: RMS of the x error over [5 s, 10 s]
  rms_em_y_last_half:
    kind: rms
    variable: controller.em[2]
    start: 5.0
    end: 10.0
    unit: m
    description: RMS of the y error over [5 s, 10 s]
  rms_em_phi_last_half:
    kind: rms
    variable: controller.em[3]
    start: 5.0
    end: 10.0
    unit: rad
    description: RMS of the phi error over [5 s, 10 s]
  rms_force_error_last_half:
    kind: rms
    variable: controller.force_error[1]
    start: 5.0
    end: 10.0
    unit: N
    description: RMS of the first internal-force error component over [5 s, 10 s]
  max_constraint_residual:
    kind: max
    variable: plant.residual
    unit: "1"
    description: largest constraint violation over the run
  max_tau_norm:
    kind: max
    variable: "sqrt(controller.tau[1]**2 + controller.tau[2]**2 + controller.tau[3]**2 + controller.tau[4]**2 + controller.tau[5]**2 + controller.tau[6]**2)"
    unit: N.m
    description: largest Euclidean norm of the six joint torques (peak torque)
  max_theta_norm:
    kind: max
    variable: controller.theta_norm
    unit: "1"
    description: largest sqrt tr(Theta^T Theta)
plots:
  - file: object_path.png
    title: "Seed 000 Theorem 4: object pose against the desired path"
    panels:
      - ylabel: "x (m)"
        series:
          - {var: "plant.q1[1]", label: "x"}
          - {var: "reference.q1d[1]", label: "x_d", style: "--"}
      - ylabel: "y (m)"
        series:
          - {var: "plant.q1[2]", label: "y"}
          - {var: "reference.q1d[2]", label: "y_d", style: "--"}
      - ylabel: "phi (rad)"
        series:
          - {var: "plant.q1[3]", label: "phi"}
          - {var: "reference.q1d[3]", label: "phi_d", style: "--"}
  - file: internal_force.png
    title: "Internal force against the 40 N squeeze"
    panels:
      - ylabel: "lambda_I (N)"
        series:
          - {var: "plant.lambda_I[1]", label: "lambda_I,1"}
          - {var: "controller.lambda_gd[1]", label: "lambda_gd,1", style: "--"}
          - {var: "plant.lambda_I[2]", label: "lambda_I,2"}
          - {var: "controller.lambda_gd[2]", label: "lambda_gd,2", style: "--"}
  - file: torques_theta.png
    title: "Joint torques and the norm of Theta"
    panels:
      - ylabel: "tau (N m)"
        series:
          - {var: "controller.tau[1]", label: "tau11"}
          - {var: "controller.tau[2]", label: "tau12"}
          - {var: "controller.tau[3]", label: "tau13"}
          - {var: "controller.tau[4]", label: "tau21"}
          - {var: "controller.tau[5]", label: "tau22"}
          - {var: "controller.tau[6]", label: "tau23"}
      - ylabel: "||Theta||"
        series:
          - {var: controller.theta_norm, label: "sqrt tr(Theta^T Theta)"}
