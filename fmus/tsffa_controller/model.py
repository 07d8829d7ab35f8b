"""TSFFAController FMU: seed 000's TS feed-forward fuzzy approximator controller.

Sized for the two-link arm (M = 2): 3 rules over (qd1, qd2), basis
chi_bar = [1; qd; qd'; qd''] (7 entries), Theta of 6 x 7; control law of Theorem 1,
2 or 3 selected by the parameter ``theorem``. Inputs and vector outputs are rows of one
array each (views, written in place), so a step is one kernel call
(:meth:`TSFFAController.step_into`).
"""

from __future__ import annotations

import math

import numpy as np

from fuzzycosim.controllers import (
    ControllerError,
    DiagonalRuleBase,
    GaussianPartition,
    ParameterError,
    TSFFAConfig,
    TSFFAController,
)
from fuzzycosim.fmus.common.controller_slave import ControllerSlave
from fuzzycosim.fmus.common.slave import FmuParameterError, FmuStepError, integer_range, is_spd, nonnegative, positive

__all__ = ["TSFFAControllerSlave"]

SETS = ((-1.0, 0.0, 1.0), 0.5)
_OUTPUTS = ("u", "u_ff", "u_hinf", "u_damp", "u_robust", "e", "s")




class TSFFAControllerSlave(ControllerSlave):
    """TS FFA controller (seed 000 §3) for M = 2 outputs."""

    uses_kernels = True

    fmu_name = "TSFFAController"
    fmu_description = (
        "TS feed-forward fuzzy approximator controller (seed 000 Theorems 1-3): "
        "u = Yd Theta chi_bar + K s + damper (+ Theorem 2 or 3 term), update law (10)"
    )
    default_stop = 20.0
    default_step = 1e-3
    M = 2

    def declare(self) -> None:
        m = self.M
        self.parameter("theorem", 1, None, "control law: 1 = (9) H-infinity, 2 = (18), 3 = (20)",
                       kind="Integer", check=integer_range(1, 3))
        self.parameter("Lam", 5.0 * np.eye(m), "1/s", "error-surface slope Lambda")
        self.parameter("K", 20.0 * np.eye(m), "N.m.s/rad", "H-infinity gain K (LMI (15) design)")
        self.parameter("psi", 1.0, "1", "nonlinear damping gain psi", check=nonnegative)
        self.parameter("rho2", 0.5, "1", "Theorem 2 attenuation level rho2", check=nonnegative)
        self.parameter("eta", 2.0, "N.m", "Theorem 3 gain eta >= sup |wa_i|", check=nonnegative)
        self.parameter("phi", 0.0, "rad/s", "Theorem 3 boundary layer (0: sign(s))",
                       check=nonnegative)
        self.parameter("gamma", 20.0, "1", "adaptation gain gamma0 of update law (10)",
                       check=nonnegative)
        self.parameter("theta_bar", 1e4, "1", "projection bound on tr(Theta^T Theta)", check=positive)
        self.parameter("eps", 1e3, "1", "smooth-projection band", check=positive)
        for i, (centers, sigma) in enumerate((SETS, SETS)):
            self.parameter(f"z{i + 1}_centers", np.array(centers), "1",
                           f"centres of the fuzzy sets on premise z{i + 1} = xd[{i + 1}]")
            self.parameter(f"z{i + 1}_sigma", sigma, "1", f"width of the sets on z{i + 1}",
                           check=positive)
        ins = [("xd", "rad", "desired command xd"), ("xd_dot", "rad/s", "desired rate"),
               ("xd_ddot", "rad/s2", "desired acceleration"), ("x", "rad", "measured output"),
               ("x_dot", "rad/s", "measured rate")]
        for name, unit, desc in ins:
            self.input(name, np.zeros(m), unit, desc)
        self._w = np.zeros((len(ins), m))
        for k, (name, _, _) in enumerate(ins):
            self._w[k] = getattr(self, name)
            setattr(self, name, self._w[k])
        self._input_block = self._w
        deps = tuple(n for name, _, _ in ins for n in self.input_names(name))
        for name, unit, desc in [("u", "N.m", "control u"),
                                 ("u_ff", "N.m", "TS FFA feed-forward Yd Theta chi_bar"),
                                 ("u_hinf", "N.m", "H-infinity term K s"),
                                 ("u_damp", "N.m", "nonlinear damper psi |eo|^2 s"),
                                 ("u_robust", "N.m", "Theorem 2 or 3 term"),
                                 ("e", "rad", "tracking error xd - x"),
                                 ("s", "rad/s", "auxiliary error e' + Lambda e")]:
            self.output(name, np.zeros(m), unit, desc, depends_on=deps)
        self.output("theta_norm", 0.0, "1", "sqrt tr(Theta^T Theta)", depends_on=deps)
        self._sig = np.zeros((len(_OUTPUTS), m))
        for k, name in enumerate(_OUTPUTS):
            self._sig[k] = getattr(self, name)
            setattr(self, name, self._sig[k])
        self._sig_new = np.zeros_like(self._sig)
        self._scal = np.zeros(1)
        self.ctrl: TSFFAController | None = None

    def _make(self) -> TSFFAController:
        cfg = TSFFAConfig(m=self.M, Lam=np.array(self.Lam), K=np.array(self.K), theorem=int(self.theorem),
                          psi=self.psi, rho2=self.rho2, eta=self.eta, phi=self.phi, gamma=self.gamma,
                          theta_bar=self.theta_bar, eps=self.eps)
        rb = DiagonalRuleBase([
            GaussianPartition(tuple(float(c) for c in getattr(self, f"z{i + 1}_centers")),
                              float(getattr(self, f"z{i + 1}_sigma")), name=f"z{i + 1}")
            for i in range(self.M)
        ])
        return TSFFAController(cfg, rb)

    def validate(self) -> list[str]:
        for name in ("Lam", "K"):
            if not is_spd(np.array(getattr(self, name))):
                return [f"parameter {name} must be symmetric positive definite"]
        try:
            self._make()
        except (ParameterError, ControllerError) as exc:
            return [str(exc)]
        return []

    def setup(self) -> None:
        try:
            self.ctrl = self._make()
        except (ParameterError, ControllerError) as exc:
            raise FmuParameterError(str(exc)) from exc

    def compute_outputs(self) -> None:
        if self.ctrl is None:
            self.setup()
        ctrl = self.ctrl
        assert ctrl is not None
        saved = ctrl.snapshot()
        try:
            ctrl.control_into(self._w, self._sig_new, self._scal)
        except ControllerError as exc:
            ctrl.restore(saved)
            raise FmuStepError(str(exc)) from exc
        self._publish()

    def _publish(self) -> None:
        self._sig[:] = self._sig_new
        self.theta_norm = math.sqrt(self._scal[0])

    def step(self, t: float, h: float) -> None:
        ctrl = self.ctrl
        assert ctrl is not None
        try:
            ctrl.step_into(h, self._w, self._sig_new, self._scal)
        except ControllerError as exc:
            raise FmuStepError(str(exc)) from exc
        self._publish()
