"""CarTorqueController FMU: adaptive backstepping torque law (56) of seed 002."""

from __future__ import annotations

from typing import Any

import numpy as np

from fuzzycosim.controllers.car import BacksteppingTorque
from fuzzycosim.fmus.common.slave import FmuStepError, FuzzySlave, integer_range, nonnegative, positive

__all__ = ["CarTorqueControllerSlave"]

P_TRUE = (0.3793, -0.0143, 0.0135)  # LABMATE p of (50)-(51)


class CarTorqueControllerSlave(FuzzySlave):
    """tau = -Kd eta~ + Y p_hat - (dV1/dq S_hat)^T; p_hat, theta_hat adapted; eta_c' by a
    filtered difference (time constant tau_f)."""

    fmu_name = "CarTorqueController"
    fmu_description = (
        "Adaptive backstepping torque controller of seed 002 (56) (Fukao et al.): wheel torques from the "
        "wheel-speed commands, with adapted dynamic parameters p_hat and kinematic theta_hat"
    )
    default_stop = 20.0
    default_step = 1e-3

    def declare(self) -> None:
        self.parameter("Kd", 5.0, "N.m.s/rad", "velocity-error gain Kd (a)", check=nonnegative)
        self.parameter("C", 5.0, "1", "adaptation gain C of p_hat (a)", check=nonnegative)
        self.parameter("L", 0.01, "1", "adaptation gain L_i of theta_hat (GUESS)", check=nonnegative)
        self.parameter("p0", 0.8 * np.array(P_TRUE), "1", "initial p_hat (80 % of the LABMATE values, GUESS)")
        self.parameter("theta0", 0.8 * np.array([0.075, 0.1]), "1", "initial theta_hat (80 %, GUESS)")
        self.parameter("tau_f", 0.01, "s", "time constant of the eta_c differentiator", check=positive)
        self.parameter("adapt_newest", 0, None,
                       "0: Euler step of the adaptation with the signals at the start of the step "
                       "(forward rectangle); 1: with the signals just received (backward rectangle, "
                       "a semi-implicit step that keeps the fast p_hat / wheel-speed oscillation "
                       "of large C stable at a step about 5 times longer)", kind="Integer",
                       check=integer_range(0, 1))
        self.input("eta", np.zeros(2), "rad/s", "measured wheel speeds")
        self.input("eta_c", np.zeros(2), "rad/s", "wheel-speed commands")
        self.input("e", np.zeros(3), "1", "kinematic tracking error")
        self.input("gains", np.full(3, 5.0), "1", "kinematic gains (ky is used)")
        deps = tuple(self.input_names("eta") + self.input_names("eta_c") + self.input_names("e")
                     + self.input_names("gains"))
        self.output("tau", np.zeros(2), "N.m", "wheel torques tau_r, tau_l", depends_on=deps)
        self.output("p_hat", np.zeros(3), "1", "adapted dynamic parameters", depends_on=deps)

    def setup(self) -> None:
        self.law = BacksteppingTorque(np.array(self.p0), np.array(self.theta0), self.Kd, self.C, self.L)
        self.prev_eta_c = np.array(self.eta_c, dtype=float)
        self.eta_c_dot = np.zeros(2)

    def compute_outputs(self) -> None:
        tau = self.law.torque(np.array(self.eta), np.array(self.eta_c), self.eta_c_dot, np.array(self.e),
                              float(self.gains[1]))
        if not np.all(np.isfinite(tau)):
            raise FmuStepError(f"torques are not finite: {tau}")
        self.tau[:] = tau
        self.p_hat[:] = self.law.p

    def step(self, t: float, h: float) -> None:
        newest = int(self.adapt_newest) == 1
        if not newest:
            self.law.adapt(h)
        eta_c = np.array(self.eta_c, dtype=float)
        raw = (eta_c - self.prev_eta_c) / h
        self.eta_c_dot = self.eta_c_dot + (h / (self.tau_f + h)) * (raw - self.eta_c_dot)
        self.prev_eta_c = eta_c
        self.compute_outputs()
        if newest:  # p_hat(t + h) = p_hat(t) - h C Y(t + h)^T eta~(t + h), then the torque with it
            self.law.adapt(h)
            self.compute_outputs()

    def internal_state(self) -> dict[str, Any]:
        last = getattr(self.law, "_last", None)
        return {"p": self.law.p, "theta": self.law.theta, "prev": self.prev_eta_c, "dot": self.eta_c_dot,
                "last": None if last is None else list(last)}

    def set_internal_state(self, state: dict[str, Any]) -> None:
        self.setup()
        self.law.p = np.array(state["p"])
        self.law.theta = np.array(state["theta"])
        self.prev_eta_c = np.array(state["prev"])
        self.eta_c_dot = np.array(state["dot"])
        if state["last"] is not None:
            self.law._last = tuple(float(v) for v in state["last"])
