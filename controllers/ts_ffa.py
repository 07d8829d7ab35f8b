"""Takagi-Sugeno feed-forward fuzzy approximator (TS FFA) controllers of seed 000 §3.

Plant class (seed 000 (1), n = 2): ``G(x) x'' = f(x) + u + w`` with ``G`` symmetric
positive definite (robots: ``G = M``). Errors ``e = xd - x``, ``s = e' + Lam e``,
``eo = [e; s]``.

TS FFA (5)-(7): rule l: IF z is X_l THEN ``u_f = Theta_l chi_bar``. With normalised
firing strengths ``xi`` (premises: desired commands only) and ``Yd = blkdiag(xi^T, ...)``
(m x m r), the approximation of the feed-forward term (3) is::

    u_f_hat = Yd Theta chi_bar,   Theta in R^{m r x (g + 1)},   chi_bar = [1; chi(xd)]

Here ``chi(xd) = [xd; xd'; xd'']`` (g = 3m), so ``chi_bar`` has ``3m + 1`` entries;
``chi = 1`` (g = 0) is the Mamdani special case. ``Yd`` and ``chi_bar`` depend only on
the reference (Remark 1: they can be computed ahead of time).

Control laws, selected by ``theorem``:

* Theorem 1 (9): ``u = u_f_hat + psi ||eo||^2 s + K s`` (H-infinity tracking);
* Theorem 2 (18): Theorem 1 ``+ (rho2^2/2) chi_bar^T chi_bar Yd Yd^T s`` (attenuates the
  fuzzy parameter error; ``Yd Yd^T = (xi^T xi) I``);
* Theorem 3 (20): Theorem 1 ``+ eta sign(s)`` (asymptotic tracking), or with a boundary
  layer ``phi > 0``: ``+ eta sat(s / phi)`` (continuous; tracking to a band of width
  ``phi``).

Update law (10) with smooth projection (Pomet & Praly)::

    Theta' = gamma Yd^T s chi_bar^T - [projection term]

which keeps ``tr(Theta^T Theta) <= theta_bar`` (``theta_bar > eps > 0``). With
``V = 1/2 s^T G s + 1/2 e^T P e + tr(Theta~^T Theta~) / (2 gamma)`` the parameter term
cancels ``s^T Yd Theta~ chi_bar``; the gain ``K`` comes from the LMI of
:mod:`controllers.lmi` (structure of seed 000 LMI (15)).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field

import numpy as np

from .errors import ControllerError, ParameterError
from .fuzzy import RuleBase
from .projection import projected_euler_step

__all__ = ["TSFFAConfig", "TSFFAController", "TSFFAOutput", "chi_bar"]


def chi_bar(xd: np.ndarray, xd_dot: np.ndarray, xd_ddot: np.ndarray) -> np.ndarray:
    """Basis vector ``chi_bar = [1; xd; xd'; xd'']``, shape (3m + 1,)."""
    return np.concatenate([[1.0], xd, xd_dot, xd_ddot])


@dataclass
class TSFFAConfig:
    """Configuration of :class:`TSFFAController`.

    Attributes
    ----------
    m : int
        Number of inputs/outputs.
    Lam, K : ndarray, shape (m, m)
        Sliding-surface matrix and H-infinity gain (symmetric positive definite).
    theorem : {1, 2, 3}
        Control law (9), (18) or (20).
    psi : float
        Nonlinear damper gain on ``||eo||^2 s`` (>= 0).
    rho2 : float
        Theorem 2 attenuation level (>= 0).
    eta : float
        Theorem 3 gain, ``eta >= sup |wa_i|`` (>= 0).
    phi : float
        Theorem 3 boundary layer (0: ``sign``, > 0: ``sat(s/phi)``).
    gamma : float
        Adaptation gain (>= 0).
    theta_bar, eps : float
        Projection bound and band, ``theta_bar > eps > 0``.
    """

    m: int
    Lam: np.ndarray
    K: np.ndarray
    theorem: int = 1
    psi: float = 1.0
    rho2: float = 0.5
    eta: float = 1.0
    phi: float = 0.0
    gamma: float = 10.0
    theta_bar: float = 1e4
    eps: float = 1e3
    extra: dict = field(default_factory=dict)

    def validate(self) -> None:
        """Raise :class:`ParameterError` naming the first invalid field."""
        if self.theorem not in (1, 2, 3):
            raise ParameterError(f"theorem must be 1, 2 or 3, got {self.theorem!r}")
        for name in ("Lam", "K"):
            a = np.atleast_2d(np.asarray(getattr(self, name), dtype=float))
            if a.shape != (self.m, self.m):
                raise ParameterError(f"{name} must have shape ({self.m}, {self.m}), got {a.shape}")
            if not np.allclose(a, a.T) or np.min(np.linalg.eigvalsh(0.5 * (a + a.T))) <= 0:
                raise ParameterError(f"{name} must be symmetric positive definite")
        for name in ("psi", "rho2", "eta", "phi", "gamma"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v >= 0):
                raise ParameterError(f"{name} must be finite and >= 0, got {v}")
        if not (self.theta_bar > self.eps > 0):
            raise ParameterError(
                f"need theta_bar > eps > 0, got theta_bar={self.theta_bar}, eps={self.eps}"
            )


@dataclass
class TSFFAOutput:
    """Signals of one control evaluation (all vectors of shape (m,))."""

    u: np.ndarray
    u_ff: np.ndarray
    u_hinf: np.ndarray
    u_damp: np.ndarray
    u_robust: np.ndarray
    e: np.ndarray
    s: np.ndarray
    xi: np.ndarray
    theta_norm_sq: float


class TSFFAController:
    """TS FFA controller of seed 000 Theorems 1-3 (see the module docstring).

    Parameters
    ----------
    config : TSFFAConfig
        Validated on construction; copied.
    rule_base : RuleBase
        Rule base over the desired positions ``xd`` (m premises).
    """

    def __init__(self, config: TSFFAConfig, rule_base: RuleBase) -> None:
        cfg = copy.deepcopy(config)
        cfg.Lam = np.atleast_2d(np.asarray(cfg.Lam, dtype=float))
        cfg.K = np.atleast_2d(np.asarray(cfg.K, dtype=float))
        cfg.validate()
        if rule_base.n_premises != cfg.m:
            raise ParameterError(f"rule_base must have m={cfg.m} premises (xd), got {rule_base.n_premises}")
        self._cfg = cfg
        self._rb = rule_base
        self._m = cfg.m
        self._r = rule_base.n_rules
        self._g1 = 3 * cfg.m + 1
        self.reset()

    @property
    def n_parameters(self) -> int:
        """Number of tuning parameters, ``m r (3m + 1)``."""
        return self._m * self._r * self._g1

    @property
    def theta(self) -> np.ndarray:
        """Copy of ``Theta``, shape (m r, 3m + 1)."""
        return self._theta.copy()

    def reset(self) -> None:
        """``Theta(0) = 0`` (inside the projection ball: ``c(Theta(0)) < 0``)."""
        self._theta = np.zeros((self._m * self._r, self._g1))
        self._last: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def _vec(self, name: str, value: np.ndarray) -> np.ndarray:
        a = np.asarray(value, dtype=float).reshape(-1)
        if a.shape != (self._m,):
            raise ControllerError(f"input {name} must have shape ({self._m},), got {a.shape}")
        if not np.all(np.isfinite(a)):
            i = int(np.flatnonzero(~np.isfinite(a))[0])
            raise ControllerError(f"input {name}[{i}] is not finite ({a[i]})")
        return a

    def control(
        self, xd: np.ndarray, xd_dot: np.ndarray, xd_ddot: np.ndarray, x: np.ndarray, x_dot: np.ndarray
    ) -> TSFFAOutput:
        """Control of Theorem 1 (9), 2 (18) or 3 (20); remembers ``s, xi, chi_bar``."""
        xd_, xdd, xddd = self._vec("xd", xd), self._vec("xd_dot", xd_dot), self._vec("xd_ddot", xd_ddot)
        x_, xdot = self._vec("x", x), self._vec("x_dot", x_dot)
        cfg = self._cfg
        e = xd_ - x_
        s = (xdd - xdot) + cfg.Lam @ e
        xi = self._rb.basis(xd_)
        cb = chi_bar(xd_, xdd, xddd)
        # Yd Theta chi_bar without forming Yd: row block i of Theta is rules of output i
        u_ff = (self._theta @ cb).reshape(self._m, self._r) @ xi
        u_hinf = cfg.K @ s
        u_damp = cfg.psi * float(e @ e + s @ s) * s
        if cfg.theorem == 2:
            u_rob = 0.5 * cfg.rho2 ** 2 * float(cb @ cb) * float(xi @ xi) * s
        elif cfg.theorem == 3:
            u_rob = cfg.eta * (np.clip(s / cfg.phi, -1.0, 1.0) if cfg.phi > 0 else np.sign(s))
        else:
            u_rob = np.zeros(self._m)
        u = u_ff + u_hinf + u_damp + u_rob
        self._last = (s.copy(), xi.copy(), cb.copy())
        return TSFFAOutput(u=u, u_ff=u_ff, u_hinf=u_hinf, u_damp=u_damp, u_robust=u_rob, e=e, s=s,
                           xi=xi, theta_norm_sq=float(np.sum(self._theta ** 2)))

    def adapt(self, h: float) -> None:
        """Integrate update law (10) of seed 000 over ``h`` (explicit Euler, smooth projection)."""
        if self._last is None:
            raise ControllerError("adapt() called before control(): no signals to adapt on")
        if not (math.isfinite(h) and h >= 0):
            raise ParameterError(f"step h must be finite and >= 0, got {h}")
        if h == 0:
            return
        s, xi, cb = self._last
        cfg = self._cfg
        # Yd^T s chi_bar^T = kron(s, xi) chi_bar^T
        rate = cfg.gamma * np.outer(np.outer(s, xi).reshape(-1), cb)
        self._theta = projected_euler_step(self._theta, rate, h, cfg.theta_bar, cfg.eps)

    def get_state(self) -> dict[str, np.ndarray]:
        """Deep copy of everything the next step depends on."""
        d = {"theta": self._theta.copy(), "has_last": np.array(self._last is not None)}
        if self._last is not None:
            d["last_s"], d["last_xi"], d["last_cb"] = (a.copy() for a in self._last)
        return d

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        """Restore what :meth:`get_state` returned."""
        theta = np.asarray(state["theta"], dtype=float)
        if theta.shape != self._theta.shape:
            raise ParameterError(f"state theta has shape {theta.shape}, expected {self._theta.shape}")
        self._theta = theta.copy()
        if bool(np.asarray(state["has_last"])):
            self._last = (np.array(state["last_s"], dtype=float), np.array(state["last_xi"], dtype=float),
                          np.array(state["last_cb"], dtype=float))
        else:
            self._last = None
