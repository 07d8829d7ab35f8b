"""MotionForceController FMU: seed 000 Theorem 4 (TS FFA motion/force control).

The array inputs are slices of one (1, 27) array (views, written in place), checked in one
kernel call with ``squeeze``; a step is the compiled kernels
:func:`controllers.motion_force.constraint_jacobians_into` and
:func:`controllers.motion_force.motion_force_control` on them, then the update law.
"""

from __future__ import annotations

import math

import numpy as np

from fuzzycosim.controllers import (
    MotionForceConfig,
    MotionForceController,
    ParameterError,
)
from fuzzycosim.controllers.motion_force import constraint_jacobians_into, motion_force_control
from fuzzycosim.fmus.common.controller_slave import ControllerSlave
from fuzzycosim.fmus.common.slave import FmuParameterError, FmuStepError, nonnegative, positive

__all__ = ["MotionForceControllerSlave"]

Q1_START = (1.2, 0.95, 0.2)
THETA_START = (1.85893952168, -1.967259064822, 0.308319543142, 0.866096344614, 1.983850705965, 0.49164560301)


class MotionForceControllerSlave(ControllerSlave):
    """TS FFA with 8 rules, chi of 10 entries, Theta 72 x 10; control (32), update (33),
    auxiliary input (38), force filter (28), torque distribution."""

    uses_kernels = True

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
        self._w = np.zeros((1, sum(n for _, n, _, _ in ins)))
        k = 0
        for name, n, _, _ in ins:
            view = self._w[0, k:k + n]
            view[:] = getattr(self, name)
            setattr(self, name, view)
            k += n
        self._input_block = self._w
        self._input_scalars = ("squeeze",)
        self._a1, self._a2, self._J = np.empty((6, 3)), np.empty((6, 6)), np.empty((9, 3))
        self._new = [np.empty(n) for n in (6, 9, 3, 3, 6)]  # tau, tau_g, em, s, lambda_gd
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
        ctrl = self.ctrl
        a1, a2, J = self._a1, self._a2, self._J
        constraint_jacobians_into(self.q1, self.theta, 0.5, a1, a2, J)
        tau, tau_g, em, s, lam_gd = self._new
        # new arrays for what the update law keeps (the controller's snapshots hold them by reference)
        lam_t, ydt_js, chi = np.empty(6), np.empty(9 * ctrl.n_rules), np.empty(ctrl.n_chi)
        nsq = motion_force_control(self.q1, self.q1_dot, J, a1, a2, self.lambda_I, self.q1d, self.q1d_dot,
                                   self.q1d_ddot, self.squeeze, ctrl._params()[0], ctrl._theta, ctrl._e_lam, tau,
                                   tau_g, em, s, lam_t, lam_gd, ydt_js, chi)
        if not all(math.isfinite(v) for v in tau):
            raise FmuStepError(f"torques are not finite: {tau}")
        ctrl._last = (ydt_js, chi, lam_t)
        self.tau[:] = tau
        self.em[:] = em
        self.s[:] = s
        self.force_error[:] = lam_t
        self.lambda_gd[:] = lam_gd
        self.theta_norm = math.sqrt(nsq)
