"""Shared FMU layer of the seed 001 adaptive fuzzy controllers (FFB and the FB baseline).

The mathematics lives in ``controllers.adaptive_fuzzy``; this class only maps FMI
variables to it. Sampling: each ``do_step(t, h)`` first integrates the update laws
(25)-(26) over ``[t, t + h]`` with the signals sampled at ``t`` (explicit Euler with
projection), then samples the inputs and computes the control for the next interval.
With the plant stepped before the controller (Gauss-Seidel), this is the usual
sampled-data loop ``u_k = k(y_k)`` with no extra delay.

The inputs ``xd, xd_dot, xd_ddot, x, x_dot`` are the rows of one (5, M) array and the
vector outputs ``u, u_ff, u_hinf, u_damp, e, s`` the rows of one (6, M) array (the
attributes are views; they are only ever written in place), so that a step is one call
of the compiled kernel (:meth:`AdaptiveFuzzyController.step_into`).
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np

from fuzzycosim.controllers import (
    AdaptiveFuzzyConfig,
    AdaptiveFuzzyController,
    ControllerError,
    DiagonalRuleBase,
    GaussianPartition,
    ParameterError,
    ProductRuleBase,
)
from fuzzycosim.fmus.common.controller_slave import ControllerSlave
from fuzzycosim.fmus.common.slave import FmuParameterError, FmuStepError, is_spd, nonnegative, positive

__all__ = ["AdaptiveFuzzySlave", "ARM_DEFAULTS"]

#: defaults shared by the two-link arm's FFB and FB controllers (GUESS values, readmes)
ARM_DEFAULTS: dict[str, Any] = {
    "Lam": 5.0 * np.eye(2),
    "K": 20.0 * np.eye(2),
    "G0": np.diag([0.5, 2.0]),
    "g_min": 0.1,
    "gamma_f": 50.0,
    "gamma_g": 0.5,
    "theta_bar_f": 1e4,
    "eps_f": 1e3,
    "theta_bar_g": 1e4,
    "eps_g": 1e3,
    "psi": 1.0,
    "rho2": 0.5,
}




class AdaptiveFuzzySlave(ControllerSlave):
    """Adaptive fuzzy controller FMU for ``x'' = f(x) + G(x) u + w``, ``x`` in R^M.

    Class attributes fix the structure (sizes cannot change after the build):

    Attributes
    ----------
    M : int
        Number of outputs/inputs of the plant.
    MODE : {"ffb", "fb"}
        Premises on the desired commands (FFB) or on the state (FB).
    PARTITIONS : tuple of (centers, sigma)
        Default Gaussian partition of each premise, in the order
        ``[z_1 .. z_2M]`` = ``[xd; xd']`` (FFB) or ``[x; x']`` (FB).
    X_UNIT, U_UNIT : str
        Units of the controlled variable and of the control.
    """

    uses_kernels = True

    M: ClassVar[int] = 1
    MODE: ClassVar[str] = "ffb"
    PARTITIONS: ClassVar[tuple[tuple[tuple[float, ...], float], ...]] = ()
    X_UNIT: ClassVar[str] = "rad"
    U_UNIT: ClassVar[str] = "N"
    DEFAULTS: ClassVar[dict[str, Any]] = {}
    RULES: ClassVar[str] = "product"  # or "diagonal": rule i = set i on every premise
    PREMISES: ClassVar[str] = "default"  # or "position": xd (FFB) / x (FB) only

    def declare(self) -> None:
        m = self.M
        d = {
            "Lam": 2.0 * np.eye(m),
            "K": 20.0 * np.eye(m),
            "psi": 1.0,
            "rho2": 0.5,
            "gamma_f": 10.0,
            "gamma_g": 1.0,
            "theta_bar_f": 1e4,
            "eps_f": 1e3,
            "theta_bar_g": 1e3,
            "eps_g": 1e2,
            "g_min": 0.5,
            "G0": 1.5 * np.eye(m),
        }
        d.update(self.DEFAULTS)
        xu, uu = self.X_UNIT, self.U_UNIT
        self.parameter("Lam", d["Lam"], "1/s", "error-surface slope Lambda in s = e' + Lambda e")
        self.parameter("K", d["K"], f"{uu}.s/{xu}", "H-infinity gain K (LMI design)")
        self.parameter("psi", d["psi"], "1", "nonlinear damping gain psi (u_damp = psi |eo|^2 s)",
                       check=nonnegative)
        self.parameter("rho2", d["rho2"], "1", "fuzzy-parameter-error attenuation rho2 (Corollary)",
                       check=nonnegative)
        self.parameter("gamma_f", d["gamma_f"], "1", "adaptation gain of f_hat, gamma_f",
                       check=nonnegative)
        self.parameter("gamma_g", d["gamma_g"], "1", "adaptation gain of G_hat, gamma_g",
                       check=nonnegative)
        self.parameter("theta_bar_f", d["theta_bar_f"], "1",
                       "projection bound on tr(theta_f^T theta_f)", check=positive)
        self.parameter("eps_f", d["eps_f"], "1", "smooth-projection band of theta_f", check=positive)
        self.parameter("theta_bar_g", d["theta_bar_g"], "1",
                       "projection bound on tr(theta_g^T theta_g)", check=positive)
        self.parameter("eps_g", d["eps_g"], "1", "smooth-projection band of theta_g", check=positive)
        self.parameter("g_min", d["g_min"], "1", "lower bound on lambda_min(G_hat)", check=positive)
        self.parameter("G0", d["G0"], "1", "initial estimate of the input matrix G_hat(0)")
        base = ["xd", "xd_dot"] if self.MODE == "ffb" else ["x", "x_dot"]
        names = [f"{b}[{j + 1}]" for b in (base[:1] if self.PREMISES == "position" else base)
                 for j in range(m)]
        for i, (centers, sigma) in enumerate(self.PARTITIONS):
            self.parameter(f"z{i + 1}_centers", np.array(centers, dtype=float), "1",
                           f"centres of the fuzzy sets on premise z{i + 1} = {names[i]}")
            self.parameter(f"z{i + 1}_sigma", float(sigma), "1",
                           f"width of the Gaussian sets on premise z{i + 1}", check=positive)
        inputs = [("xd", xu, "desired command xd"),
                  ("xd_dot", f"{xu}/s", "desired rate xd'"),
                  ("xd_ddot", f"{xu}/s2", "desired acceleration xd''"),
                  ("x", xu, "measured output x"),
                  ("x_dot", f"{xu}/s", "measured rate x'")]
        for name, unit, desc in inputs:
            self.input(name, np.zeros(m), unit, desc)
        deps = tuple(n for name, _, _ in inputs for n in self.input_names(name))
        outputs = [("u", uu, "control u = u_ff + u_hinf + u_damp"),
                   ("u_ff", uu, "feedforward fuzzy compensator"),
                   ("u_hinf", uu, "H-infinity term K s"),
                   ("u_damp", uu, "nonlinear damper"),
                   ("e", xu, "tracking error e = xd - x"),
                   ("s", f"{xu}/s", "auxiliary error s = e' + Lambda e")]
        for name, unit, desc in outputs:
            self.output(name, np.zeros(m), unit, desc, depends_on=deps)
        self.output("theta_f_norm", 0.0, "1", "sqrt tr(theta_f^T theta_f)", depends_on=deps)
        self.output("theta_g_norm", 0.0, "1", "sqrt tr(theta_g^T theta_g)", depends_on=deps)
        self.output("g_hat_min_eig", 0.0, "1", "lambda_min(G_hat) at the current premises",
                    depends_on=deps)
        self._w = np.zeros((len(inputs), m))
        for k, (name, _, _) in enumerate(inputs):
            self._w[k] = getattr(self, name)
            setattr(self, name, self._w[k])
        self._input_block = self._w
        self._sig = np.zeros((len(outputs), m))
        for k, (name, _, _) in enumerate(outputs):
            setattr(self, name, self._sig[k])
        self._sig_new = np.zeros((len(outputs), m))
        self._scal = np.zeros(3)
        self.ctrl: AdaptiveFuzzyController | None = None

    # ------------------------------------------------------------------ helpers
    def _config(self) -> AdaptiveFuzzyConfig:
        return AdaptiveFuzzyConfig(
            mode=self.MODE, m=self.M, Lam=np.array(self.Lam), K=np.array(self.K),
            psi=self.psi, rho2=self.rho2, gamma_f=self.gamma_f, gamma_g=self.gamma_g,
            theta_bar_f=self.theta_bar_f, eps_f=self.eps_f, theta_bar_g=self.theta_bar_g,
            eps_g=self.eps_g, g_min=self.g_min, G0=np.array(self.G0), premises=self.PREMISES,
        )

    def _rule_base(self) -> ProductRuleBase | DiagonalRuleBase:
        parts = [
            GaussianPartition(tuple(float(c) for c in getattr(self, f"z{i + 1}_centers")),
                              float(getattr(self, f"z{i + 1}_sigma")), name=f"z{i + 1}")
            for i in range(len(self.PARTITIONS))
        ]
        return DiagonalRuleBase(parts) if self.RULES == "diagonal" else ProductRuleBase(parts)

    def validate(self) -> list[str]:
        problems = []
        for name in ("Lam", "K", "G0"):
            if not is_spd(getattr(self, name)):
                problems.append(f"parameter {name} must be symmetric positive definite")
        if not problems:
            try:
                self._config().validate()
                AdaptiveFuzzyController(self._config(), self._rule_base())
            except (ParameterError, ControllerError, ValueError) as exc:
                problems.append(str(exc))
        return problems

    def setup(self) -> None:
        try:
            self.ctrl = AdaptiveFuzzyController(self._config(), self._rule_base())
        except (ParameterError, ControllerError) as exc:
            raise FmuParameterError(str(exc)) from exc

    def _publish(self) -> None:
        """Copy the new signals to the outputs, or fail (outputs unchanged) if ``u`` is not finite."""
        new = self._sig_new
        u = new[0]
        if not all(math.isfinite(v) for v in u):
            raise FmuStepError(f"control is not finite: u = {u}")
        self._sig[:] = new
        scal = self._scal
        self.theta_f_norm = math.sqrt(scal[0])
        self.theta_g_norm = math.sqrt(scal[1])
        self.g_hat_min_eig = float(scal[2])

    def compute_outputs(self) -> None:
        if self.ctrl is None:
            self.setup()
        ctrl = self.ctrl
        assert ctrl is not None
        saved = ctrl.snapshot()
        try:
            ctrl.control_into(self._w, self._sig_new, self._scal)
            self._publish()
        except (ControllerError, FmuStepError) as exc:
            ctrl.restore(saved)
            raise FmuStepError(str(exc)) from exc

    def step(self, t: float, h: float) -> None:
        ctrl = self.ctrl
        assert ctrl is not None
        saved = ctrl.snapshot()
        try:
            ctrl.step_into(h, self._w, self._sig_new, self._scal)
            self._publish()
        except (ControllerError, FmuStepError) as exc:
            ctrl.restore(saved)
            raise FmuStepError(str(exc)) from exc
