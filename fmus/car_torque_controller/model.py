"""CarTorqueController FMU: adaptive backstepping torque law (56) of seed 002.

The inputs ``eta, eta_c, e, gains`` are slices of one (1, 10) array (the attributes are
views, only ever written in place), so that a step, the differentiator and the law with
its adaptation, is one call of the compiled kernel :func:`torque_slave_step`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from fuzzycosim.controllers.car import BacksteppingTorque, backstepping_adapt, backstepping_torque
from fuzzycosim.controllers.jit import kernel
from fuzzycosim.fmus.common.slave import FmuStepError, FuzzySlave, integer_range, nonnegative, positive

__all__ = ["CarTorqueControllerSlave", "torque_slave_step"]

P_TRUE = (0.3793, -0.0143, 0.0135)  # LABMATE p of (50)-(51)


@kernel
def _torque_outputs(W: np.ndarray, p: np.ndarray, theta: np.ndarray, Kd: float, last: np.ndarray,
                    dot: np.ndarray, tau: np.ndarray, p_hat: np.ndarray) -> int:
    """(56) from the inputs ``W`` into ``tau`` (2,) and ``p_hat`` (3,); 0, or 1 (2) when an input
    (a torque) is not finite (outputs unchanged)."""
    t = np.empty(2)
    if not backstepping_torque(W[0, 0:2], W[0, 2:4], dot, W[0, 4:7], W[0, 8], p, theta, Kd, last, t):
        return 1
    if not (math.isfinite(t[0]) and math.isfinite(t[1])):
        return 2
    tau[0], tau[1] = t[0], t[1]
    for i in range(3):
        p_hat[i] = p[i]
    return 0


@kernel
def torque_slave_step(W: np.ndarray, p: np.ndarray, theta: np.ndarray, last: np.ndarray, has_last: bool,
                      prev: np.ndarray, dot: np.ndarray, prm: np.ndarray, h: float, newest: bool, adapt_on: bool,
                      tau: np.ndarray, p_hat: np.ndarray) -> int:
    """One step of the FMU: adaptation, the ``eta_c`` differentiator, the torques (56).

    Parameters
    ----------
    W : ndarray, shape (1, 10)
        Inputs ``[eta (2), eta_c (2), e (3), gains (3)]``.
    p, theta : ndarray, shapes (3,), (2,)
        Adapted parameters (updated in place).
    last : ndarray, shape (8,)
        Signals of the last torque (updated in place); ``has_last`` whether there is one.
    prev, dot : ndarray, shape (2,)
        The differentiator: the previous command and the filtered derivative
        ``dot += h / (tau_f + h) ((eta_c - prev) / h - dot)`` (updated in place).
    prm : ndarray, shape (4,)
        ``[Kd, C, L, tau_f]``.
    h : float
        Step length, s.
    newest : bool
        Adapt with the signals just received (after the torque, which is then computed
        again) rather than those of the step's start.
    adapt_on : bool
        Whether the parameters adapt.
    tau, p_hat : ndarray, shapes (2,), (3,)
        Outputs.

    Returns
    -------
    int
        0; 1 a wheel speed or command is not finite; 2 a torque is not finite.
    """
    Kd, C, L, tau_f = prm[0], prm[1], prm[2], prm[3]
    if not newest and adapt_on and has_last:
        backstepping_adapt(last, C, L, h, p, theta)
    g = h / (tau_f + h)
    for i in range(2):
        ec = W[0, 2 + i]
        raw = (ec - prev[i]) / h
        dot[i] = dot[i] + g * (raw - dot[i])
        prev[i] = ec
    code = _torque_outputs(W, p, theta, Kd, last, dot, tau, p_hat)
    if code == 0 and newest:  # p_hat(t + h) = p_hat(t) - h C Y(t + h)^T eta~(t + h), then the torque with it
        if adapt_on:
            backstepping_adapt(last, C, L, h, p, theta)
        code = _torque_outputs(W, p, theta, Kd, last, dot, tau, p_hat)
    return code


class CarTorqueControllerSlave(FuzzySlave):
    """tau = -Kd eta~ + Y p_hat - (dV1/dq S_hat)^T; p_hat, theta_hat adapted; eta_c' by a
    filtered difference (time constant tau_f)."""

    uses_kernels = True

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
        ins = [("eta", np.zeros(2), "rad/s", "measured wheel speeds"),
               ("eta_c", np.zeros(2), "rad/s", "wheel-speed commands"),
               ("e", np.zeros(3), "1", "kinematic tracking error"),
               ("gains", np.full(3, 5.0), "1", "kinematic gains (ky is used)")]
        for name, value, unit, desc in ins:
            self.input(name, value, unit, desc)
        self._w = np.zeros((1, sum(len(v) for _, v, _, _ in ins)))
        k = 0
        for name, value, _, _ in ins:
            view = self._w[0, k:k + len(value)]
            view[:] = getattr(self, name)
            setattr(self, name, view)
            k += len(value)
        self._input_block = self._w
        deps = tuple(self.input_names("eta") + self.input_names("eta_c") + self.input_names("e")
                     + self.input_names("gains"))
        self.output("tau", np.zeros(2), "N.m", "wheel torques tau_r, tau_l", depends_on=deps)
        self.output("p_hat", np.zeros(3), "1", "adapted dynamic parameters", depends_on=deps)

    def setup(self) -> None:
        self.law = BacksteppingTorque(np.array(self.p0), np.array(self.theta0), self.Kd, self.C, self.L)
        self.prev_eta_c = np.array(self.eta_c, dtype=float)
        self.eta_c_dot = np.zeros(2)
        self._prm = np.array([self.Kd, self.C, self.L, self.tau_f])

    def _raise(self, code: int) -> None:
        if code == 1:
            raise FmuStepError("wheel speeds or commands are not finite")
        raise FmuStepError(f"torques are not finite: {self.law.last}")

    def compute_outputs(self) -> None:
        law = self.law
        code = _torque_outputs(self._w, law.p, law.theta, law.Kd, law.last, self.eta_c_dot, self.tau, self.p_hat)
        if code:
            self._raise(code)
        law.has_last = True

    def step(self, t: float, h: float) -> None:
        law = self.law
        code = torque_slave_step(self._w, law.p, law.theta, law.last, law.has_last, self.prev_eta_c,
                                 self.eta_c_dot, self._prm, h, self.adapt_newest == 1, law.adapt_on, self.tau,
                                 self.p_hat)
        if code:
            self._raise(code)
        law.has_last = True

    def internal_state(self) -> dict[str, Any]:
        law = self.law
        return {"p": law.p, "theta": law.theta, "prev": self.prev_eta_c, "dot": self.eta_c_dot,
                "last": list(law.last) if law.has_last else None}

    def set_internal_state(self, state: dict[str, Any]) -> None:
        self.setup()
        self.law.p = np.array(state["p"], dtype=float)
        self.law.theta = np.array(state["theta"], dtype=float)
        self.prev_eta_c = np.array(state["prev"], dtype=float)
        self.eta_c_dot = np.array(state["dot"], dtype=float)
        if state["last"] is not None:
            self.law.last[:] = state["last"]
            self.law.has_last = True
