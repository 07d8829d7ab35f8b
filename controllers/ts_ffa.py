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

The control laws and the update law are the compiled kernels :func:`ts_ffa_control`,
:func:`ts_ffa_adapt` and :func:`ts_ffa_step` (see :mod:`controllers.jit`).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field

import numpy as np

from .errors import ControllerError, ParameterError
from .fuzzy import RuleBase, fuzzy_basis
from .jit import kernel
from .linalg import dot, pairwise_sum
from .projection import projected_euler_flat

__all__ = ["TSFFAConfig", "TSFFAController", "TSFFAOutput", "chi_bar", "ts_ffa_adapt", "ts_ffa_control",
           "ts_ffa_step"]

_INPUTS = ("xd", "xd_dot", "xd_ddot", "x", "x_dot")
#: scalars at the head of the packed parameters: theorem, psi, rho2, eta, phi, gamma, theta_bar, eps
_NP = 8


@kernel
def ts_ffa_control(P: np.ndarray, centers: np.ndarray, sigmas: np.ndarray, starts: np.ndarray,
                   idx: np.ndarray, theta: np.ndarray, w: np.ndarray, sig: np.ndarray, xi: np.ndarray,
                   cb: np.ndarray, scal: np.ndarray) -> int:
    """Control of Theorem 1 (9), 2 (18) or 3 (20) of seed 000.

    ``e = xd - x``, ``s = (xd' - x') + Lam e``, ``xi = basis(xd)``, ``chi_bar = [1; xd; xd';
    xd'']``, ``u_ff = Yd Theta chi_bar``, ``u_hinf = K s``, ``u_damp = psi (e.e + s.s) s``;
    Theorem 2: ``+ (rho2^2/2) (chi_bar.chi_bar)(xi.xi) s``; Theorem 3: ``+ eta sat(s/phi)``
    (``sign(s)`` for ``phi = 0``).

    Parameters
    ----------
    P : ndarray, shape (8 + 2 m^2,)
        ``[theorem, psi, rho2, eta, phi, gamma, theta_bar, eps, Lam.flat, K.flat]``.
    centers, sigmas, starts, idx : ndarray
        The rule base over ``xd`` (:func:`controllers.fuzzy.fuzzy_basis`), ``r`` rules.
    theta : ndarray, shape (m r, 3 m + 1)
    w : ndarray, shape (5, m)
        Inputs ``xd, xd', xd'', x, x'``.
    sig : ndarray, shape (7, m)
        Output rows ``u, u_ff, u_hinf, u_damp, u_robust, e, s``.
    xi : ndarray, shape (r,)
    cb : ndarray, shape (3 m + 1,)
        Output: basis functions and ``chi_bar``.
    scal : ndarray, shape (1,)
        Output: ``tr(Theta^T Theta)``.

    Returns
    -------
    int
        -1, or ``k m + i`` for the first non-finite input ``w[k, i]``.
    """
    m = w.shape[1]
    r = idx.shape[0]
    for k in range(5):
        for i in range(m):
            if not math.isfinite(w[k, i]):
                return k * m + i
    theorem, psi, rho2, eta, phi = P[0], P[1], P[2], P[3], P[4]
    Lam = P[_NP:_NP + m * m].reshape((m, m))
    K = P[_NP + m * m:_NP + 2 * m * m].reshape((m, m))
    e = np.empty(m)
    s = np.empty(m)
    for i in range(m):
        e[i] = w[0, i] - w[3, i]
    for i in range(m):
        s[i] = (w[1, i] - w[4, i]) + dot(Lam[i], e)
    fuzzy_basis(w[0].copy(), centers, sigmas, starts, idx, xi)
    cb[0] = 1.0
    for i in range(m):
        cb[1 + i] = w[0, i]
        cb[1 + m + i] = w[1, i]
        cb[1 + 2 * m + i] = w[2, i]
    n = m * r
    v = np.empty(n)
    for k in range(n):
        v[k] = dot(theta[k], cb)
    damp = psi * (dot(e, e) + dot(s, s))
    rob2 = 0.5 * rho2**2 * dot(cb, cb) * dot(xi, xi)
    for i in range(m):
        u_ff = dot(v[i * r:(i + 1) * r], xi)
        u_hinf = dot(K[i], s)
        u_damp = damp * s[i]
        if theorem == 2:
            u_rob = rob2 * s[i]
        elif theorem == 3:
            if phi > 0:
                u_rob = eta * min(1.0, max(-1.0, s[i] / phi))
            else:
                u_rob = eta * (1.0 if s[i] > 0 else (-1.0 if s[i] < 0 else 0.0 * s[i]))
        else:
            u_rob = 0.0
        sig[0, i] = u_ff + u_hinf + u_damp + u_rob
        sig[1, i] = u_ff
        sig[2, i] = u_hinf
        sig[3, i] = u_damp
        sig[4, i] = u_rob
        sig[5, i] = e[i]
        sig[6, i] = s[i]
    flat = theta.reshape(-1)
    sq = np.empty(flat.shape[0])
    for k in range(flat.shape[0]):
        sq[k] = flat[k] * flat[k]
    scal[0] = pairwise_sum(sq)
    return -1


@kernel
def ts_ffa_adapt(P: np.ndarray, theta: np.ndarray, s: np.ndarray, xi: np.ndarray, cb: np.ndarray,
                 h: float) -> np.ndarray:
    """Update law (10) of seed 000 over ``h``: ``Theta' = Proj(gamma kron(s, xi) chi_bar^T)``.

    Explicit Euler with smooth projection and radial safeguard
    (:func:`controllers.projection.projected_euler_flat`).

    Parameters
    ----------
    P : ndarray
        Packed parameters (see :func:`ts_ffa_control`).
    theta : ndarray, shape (m r, 3 m + 1)
        Not modified.
    s : ndarray, shape (m,)
    xi : ndarray, shape (r,)
    cb : ndarray, shape (3 m + 1,)
        Signals of the last control.
    h : float
        Step length, s.

    Returns
    -------
    ndarray, shape (m r, 3 m + 1)
        The new ``Theta``.
    """
    gamma, theta_bar, eps = P[5], P[6], P[7]
    m = s.shape[0]
    r = xi.shape[0]
    g1 = cb.shape[0]
    rate = np.empty((m * r, g1))
    for i in range(m):
        for l in range(r):
            a = s[i] * xi[l]
            for k in range(g1):
                rate[i * r + l, k] = gamma * (a * cb[k])
    out = projected_euler_flat(theta.reshape(-1), rate.reshape(-1), h, theta_bar, eps)
    return out.reshape((m * r, g1))


@kernel
def ts_ffa_step(P: np.ndarray, centers: np.ndarray, sigmas: np.ndarray, starts: np.ndarray, idx: np.ndarray,
                theta: np.ndarray, last: np.ndarray, h: float, new_last: np.ndarray, w: np.ndarray,
                sig: np.ndarray, scal: np.ndarray) -> tuple[np.ndarray, int]:
    """:func:`ts_ffa_adapt` over ``h`` with ``last = [s, xi, chi_bar]``, then :func:`ts_ffa_control`.

    Returns the new ``Theta`` and the status of the control; ``new_last`` receives the new
    ``[s, xi, chi_bar]``.
    """
    m = w.shape[1]
    r = idx.shape[0]
    new = ts_ffa_adapt(P, theta, last[:m], last[m:m + r], last[m + r:], h)
    bad = ts_ffa_control(P, centers, sigmas, starts, idx, new, w, sig, new_last[m:m + r], new_last[m + r:], scal)
    for i in range(m):
        new_last[i] = sig[6, i]
    return new, bad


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
        self._P = np.concatenate([
            np.array([cfg.theorem, cfg.psi, cfg.rho2, cfg.eta, cfg.phi, cfg.gamma, cfg.theta_bar, cfg.eps],
                     dtype=float), np.ravel(cfg.Lam), np.ravel(cfg.K)])
        self._rb_arrays = rule_base.kernel_arrays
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
        #: ``[s, xi, chi_bar]`` of the last control, shape (m + r + 3m + 1,), or None
        self._last_v: np.ndarray | None = None

    @property
    def _last(self) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        v = self._last_v
        if v is None:
            return None
        m, r = self._m, self._r
        return v[:m], v[m:m + r], v[m + r:]

    def _vec(self, name: str, value: np.ndarray) -> np.ndarray:
        a = np.asarray(value, dtype=float).reshape(-1)
        if a.shape != (self._m,):
            raise ControllerError(f"input {name} must have shape ({self._m},), got {a.shape}")
        return a

    def _raise_bad_input(self, bad: int, w: np.ndarray) -> None:
        k, i = divmod(bad, self._m)
        raise ControllerError(f"input {_INPUTS[k]}[{i}] is not finite ({w[k, i]})")

    def control_into(self, w: np.ndarray, sig: np.ndarray, scal: np.ndarray) -> None:
        """:meth:`control` on stacked inputs ``w`` (5, m); rows ``u, u_ff, u_hinf, u_damp,
        u_robust, e, s`` into ``sig`` (7, m), ``tr(Theta^T Theta)`` into ``scal`` (1,)."""
        m, r = self._m, self._r
        last = np.empty(m + r + self._g1)
        c, sg, st, idx = self._rb_arrays
        bad = ts_ffa_control(self._P, c, sg, st, idx, self._theta, w, sig, last[m:m + r], last[m + r:], scal)
        if bad >= 0:
            self._raise_bad_input(bad, w)
        last[:m] = sig[6]
        self._last_v = last

    def step_into(self, h: float, w: np.ndarray, sig: np.ndarray, scal: np.ndarray) -> None:
        """:meth:`adapt` over ``h`` then :meth:`control_into`, in one kernel call (nothing is
        changed on a non-finite input)."""
        if self._last_v is None:
            raise ControllerError("adapt() called before control(): no signals to adapt on")
        new_last = np.empty_like(self._last_v)
        c, sg, st, idx = self._rb_arrays
        theta, bad = ts_ffa_step(self._P, c, sg, st, idx, self._theta, self._last_v, h, new_last, w, sig, scal)
        if bad >= 0:
            self._raise_bad_input(bad, w)
        self._theta, self._last_v = theta, new_last

    def snapshot(self) -> tuple[np.ndarray, np.ndarray | None]:
        """The current state by reference (the arrays are replaced, never mutated)."""
        return self._theta, self._last_v

    def restore(self, snap: tuple[np.ndarray, np.ndarray | None]) -> None:
        """Return to a :meth:`snapshot`."""
        self._theta, self._last_v = snap

    def control(
        self, xd: np.ndarray, xd_dot: np.ndarray, xd_ddot: np.ndarray, x: np.ndarray, x_dot: np.ndarray
    ) -> TSFFAOutput:
        """Control of Theorem 1 (9), 2 (18) or 3 (20); remembers ``s, xi, chi_bar``."""
        w = np.empty((5, self._m))
        for k, (name, v) in enumerate(zip(_INPUTS, (xd, xd_dot, xd_ddot, x, x_dot), strict=True)):
            w[k] = self._vec(name, v)
        sig = np.empty((7, self._m))
        scal = np.empty(1)
        self.control_into(w, sig, scal)
        _, xi, _ = self._last  # type: ignore[misc]
        return TSFFAOutput(u=sig[0], u_ff=sig[1], u_hinf=sig[2], u_damp=sig[3], u_robust=sig[4], e=sig[5],
                           s=sig[6], xi=xi.copy(), theta_norm_sq=float(scal[0]))

    def adapt(self, h: float) -> None:
        """Integrate update law (10) of seed 000 over ``h`` (explicit Euler, smooth projection)."""
        if self._last_v is None:
            raise ControllerError("adapt() called before control(): no signals to adapt on")
        if not (math.isfinite(h) and h >= 0):
            raise ParameterError(f"step h must be finite and >= 0, got {h}")
        if h == 0:
            return
        s, xi, cb = self._last  # type: ignore[misc]
        self._theta = ts_ffa_adapt(self._P, self._theta, s, xi, cb, float(h))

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
        self._theta = np.ascontiguousarray(theta, dtype=float).copy()
        if bool(np.asarray(state["has_last"])):
            self._last_v = np.concatenate([np.asarray(state["last_s"], dtype=float),
                                           np.asarray(state["last_xi"], dtype=float),
                                           np.asarray(state["last_cb"], dtype=float)])
        else:
            self._last_v = None
