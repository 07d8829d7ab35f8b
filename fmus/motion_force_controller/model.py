"""MotionForceController FMU: seed 000 Theorem 4 (TS FFA motion/force control)."""

from __future__ import annotations

import numpy as np

from fuzzycosim.controllers import (
    ControllerError,
    MotionForceConfig,
    MotionForceController,
    ParameterError,
    constraint_jacobians,
)
from fuzzycosim.fmus.common.controller_slave import ControllerSlave
from fuzzycosim.fmus.common.slave import FmuParameterError, FmuStepError, nonnegative, positive

__all__ = ["MotionForceControllerSlave"]

Q1_START = (1.2, 0.95, 0.2)
THETA_START = (1.85893952168, -1.967259064822, 0.308319543142, 0.866096344614, 1.983850705965, 0.49164560301)


class MotionForceControllerSlave(ControllerSlave):
    """TS FFA with 8 rules, chi of 10 entries, Theta 72 x 10; control (32), update (33),
    auxiliary input (38), force filter (28), torque distribution."""

    fmu_name = "MotionForceController"
    fmu_description = (
        "Motion/force controller of seed 000 Theorem 4 for two robots holding an object: TS FFA "
        "(8 rules, Theta 72 x 10), control (32), update (33), auxiliary input (38), force filter (28)"
    )
    default_stop = 10.0
    default_step = 1e-3

    def declare(self) -> None:
        self.parameter("Lam", 5.0 * np.eye(3), "1/s", "Lambda_m of q1a' = Lambda_m em + q1d'")
        self.parameter("K", 50.0 * np.eye(3), "1", "gain K (LMI (39))")
        self.parameter("Pm", 10.0 * np.eye(3), "1", "gain Pm of the auxiliary input (38) (LMI (39))")
        self.parameter("Psi_se", np.eye(3), "1", "Psi_se of the auxiliary input (38)")
        self.parameter("rho", 1.0, "1", "attenuation level rho", check=nonnegative)
        self.parameter("gamma", 100.0, "1", "adaptation gain gamma of (33)", check=nonnegative)
        self.parameter("theta_bar", 1e4, "1", "projection bound on tr(Theta^T Theta)", check=positive)
        self.parameter("eps", 1e3, "1", "smooth-projection band", check=positive)
        self.parameter("kf", 1.0, "1", "force gain kf", check=nonnegative)
        self.parameter("eta1", 10.0, "1/s", "force filter eta1 of (28)", check=nonnegative)
        self.parameter("eta2", 10.0, "1/s", "force filter eta2 of (28)", check=nonnegative)
        # start values: a consistent configuration (the plant's default initial pose and its
        # inverse kinematics), so that the FMU also initializes alone, with no input set
        starts = {"q1": Q1_START, "theta": THETA_START, "q1d": Q1_START}
        ins = [("q1", 3, "1", "object pose"), ("q1_dot", 3, "1/s", "object velocity"),
               ("theta", 6, "rad", "joint angles"), ("lambda_I", 6, "N", "measured internal force"),
               ("q1d", 3, "1", "desired pose"), ("q1d_dot", 3, "1/s", "desired velocity"),
               ("q1d_ddot", 3, "1/s2", "desired acceleration")]
        for name, n, unit, desc in ins:
            self.input(name, np.array(starts.get(name, np.zeros(n)), dtype=float), unit, desc)
        self.input("squeeze", 40.0, "N", "desired squeeze magnitude")
        deps = tuple(v for name, *_ in ins for v in self.input_names(name)) + ("squeeze",)
        for name, n, unit, desc in [("tau", 6, "N.m", "joint torques"), ("em", 3, "1", "motion error q1d - q1"),
                                    ("s", 3, "1/s", "auxiliary error"),
                                    ("force_error", 6, "N", "lambda_gd - lambda_I"),
                                    ("lambda_gd", 6, "N", "desired internal force")]:
            self.output(name, np.zeros(n), unit, desc, depends_on=deps)
        self.output("theta_norm", 0.0, "1", "sqrt tr(Theta^T Theta)", depends_on=deps)
        self.ctrl: MotionForceController | None = None

    def _make(self) -> MotionForceController:
        return MotionForceController(MotionForceConfig(
            Lam=np.array(self.Lam), K=np.array(self.K), Pm=np.array(self.Pm), Psi_se=np.array(self.Psi_se),
            rho=self.rho, gamma=self.gamma, theta_bar=self.theta_bar, eps=self.eps, kf=self.kf,
            eta1=self.eta1, eta2=self.eta2))

    def validate(self) -> list[str]:
        try:
            self._make()
        except ParameterError as exc:
            return [str(exc)]
        return []

    def setup(self) -> None:
        try:
            self.ctrl = self._make()
        except ParameterError as exc:
            raise FmuParameterError(str(exc)) from exc

    def compute_outputs(self) -> None:
        if self.ctrl is None:
            self.setup()
        try:
            a1, a2, J = constraint_jacobians(np.array(self.q1), np.array(self.theta))
            out = self.ctrl.control(np.array(self.q1), np.array(self.q1_dot), J, a1, a2, np.array(self.lambda_I),
                                    np.array(self.q1d), np.array(self.q1d_dot), np.array(self.q1d_ddot),
                                    float(self.squeeze))
        except (ControllerError, np.linalg.LinAlgError) as exc:
            raise FmuStepError(str(exc)) from exc
        if not np.all(np.isfinite(out.tau)):
            raise FmuStepError(f"torques are not finite: {out.tau}")
        self.tau[:] = out.tau
        self.em[:] = out.em
        self.s[:] = out.s
        self.force_error[:] = out.force_error
        self.lambda_gd[:] = out.lam_gd
        self.theta_norm = float(np.sqrt(out.theta_norm_sq))
