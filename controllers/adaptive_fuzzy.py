"""Mixed feedforward/feedback (FFB) adaptive fuzzy controller of seed 001 and FB baseline.

Plant class (seed 001 (1)): ``x'' = f(x) + G(x) u + w``, ``x`` in R^m, ``G`` symmetric
positive definite, ``f`` and ``G`` unknown, ``w`` bounded.  The mathematics of seed 001
is mostly lost in the seed text; what follows is reconstructed (seed-models §2.2).

Errors: ``e = xd - x``, ``s = e' + Lam e``, ``eo = [e; s]``.

FFB law (mode ``"ffb"``, seed 001 (16)-(18), reconstructed).  Premises are the
desired commands only, ``z = [xd; xd']`` (2m values), ``xi = basis(z)`` (r,),
``Yd = blkdiag(xi^T, ..., xi^T)`` (m, m r)::

    f_hat = Yd theta_f                  theta_f (m r,), theta_f.reshape(m, r)[i] -> f_i
    G_hat = sum_l xi_l Theta_g[l]       Theta_g (r, m, m), each Theta_g[l] symmetric
    u_ff  = G_hat^{-1} (xd'' - f_hat)   feed-forward fuzzy compensator (seed 001 (17))
    u_hinf = K s                        H-infinity term, K from LMI (27) (see lmi.py)
    u_damp = (psi ||eo||^2 + (rho2^2/2) xi^T xi) s      nonlinear damper + Corollary term
    u = u_ff + u_hinf + u_damp

FB baseline (mode ``"fb"``): premises are the state ``z = [x; x']`` and
``u_ff = G_hat^{-1}(xd'' + Lam e' - f_hat)`` (feedback-linearising law (5) with fuzzy
``f``, ``G``); the damper defaults to zero (seed 001 Remark 4) but ``psi``, ``rho2`` are
honoured if set.

Update laws (seed 001 (25)-(26), reconstructed from
``V = 1/2 s^T s + 1/2 e^T P e + tr(theta~^T theta~)/(2 gamma_f) + sum_l
tr(G~_l^T G~_l)/(2 gamma_g)``).  From ``s' = ... + Yd theta~_f + sum_l xi_l G~_l u_ff``::

    theta_f'    = Proj(-gamma_f Yd^T s)
    Theta_g[l]' = Proj(-gamma_g xi_l sym(s u_ff^T)),   sym(A) = (A + A^T)/2

The symmetric form is valid because each ``G~_l`` is symmetric:
``s^T G~ u = tr(G~ u s^T) = tr(G~ sym(u s^T))``.  ``Proj`` is the smooth projection of
update law (10) of seed 000 on ``tr(theta^T theta) <= theta_bar`` (one ball for
``theta_f``, one for the whole stack ``Theta_g``), integrated over the controller step
``h`` by explicit Euler with a radial safeguard (:func:`projected_euler_step`).  After
each step every ``Theta_g[l]`` is projected onto ``{lambda_min >= g_min}``
(:func:`project_min_eigenvalue`).  Because ``lambda_min`` is concave on symmetric
matrices and ``G_hat`` is a convex combination of the ``Theta_g[l]`` (``xi >= 0``,
``sum xi = 1``), ``lambda_min(G_hat) >= sum_l xi_l lambda_min(Theta_g[l]) >= g_min``, so
``u_ff`` is always well defined.  If the eigenvalue projection pushes ``Theta_g`` out of
its ball, the stack is shrunk towards ``(g_min I, ..., g_min I)`` (which lies in both
sets) until it is back on the ball, so both constraints hold after every step.

Initial values: ``theta_f = 0``, ``Theta_g[l] = G0`` for all ``l``.

The control law and the update laws are the compiled kernels :func:`adaptive_fuzzy_control`
and :func:`adaptive_fuzzy_adapt` (see :mod:`controllers.jit`); the class checks inputs,
holds the parameters and calls them.
"""

from __future__ import annotations

import copy
import logging
import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from .errors import ControllerError, ParameterError
from .fuzzy import RuleBase, fuzzy_basis
from .jit import kernel
from .linalg import dot, pairwise_sum, solve, sym_min_eig
from .projection import project_min_eigenvalue_sym, projected_euler_flat

__all__ = [
    "AdaptiveFuzzyConfig",
    "AdaptiveFuzzyController",
    "ControlOutput",
    "adaptive_fuzzy_adapt",
    "adaptive_fuzzy_control",
]

logger = logging.getLogger(__name__)

#: order of the controller's inputs in ``w`` and in the status of :func:`adaptive_fuzzy_control`
_INPUTS = ("xd", "xd_dot", "xd_ddot", "x", "x_dot")
#: number of scalars at the head of the packed parameter vector ``P`` (see :func:`pack_parameters`)
_NP = 11


def pack_parameters(cfg: AdaptiveFuzzyConfig, Lam: np.ndarray, K: np.ndarray) -> np.ndarray:
    """The packed parameter vector ``P`` the kernels take, shape (11 + 2 m^2,).

    ``P = [psi, rho2, gamma_f, gamma_g, theta_bar_f, eps_f, theta_bar_g, eps_g, g_min,
    ffb (1/0), position premises (1/0), Lam.flat, K.flat]``.
    """
    head = [cfg.psi, cfg.rho2, cfg.gamma_f, cfg.gamma_g, cfg.theta_bar_f, cfg.eps_f, cfg.theta_bar_g,
            cfg.eps_g, cfg.g_min, 1.0 if cfg.mode == "ffb" else 0.0, 1.0 if cfg.premises == "position" else 0.0]
    return np.concatenate([np.array(head, dtype=float), np.ravel(Lam), np.ravel(K)])


@kernel
def adaptive_fuzzy_control(
    P: np.ndarray, centers: np.ndarray, sigmas: np.ndarray, starts: np.ndarray, idx: np.ndarray,
    theta_f: np.ndarray, Theta_g: np.ndarray, w: np.ndarray, sig: np.ndarray, xi: np.ndarray,
    scal: np.ndarray,
) -> int:
    """FFB/FB control law ``u = u_ff + K s + u_damp`` (seed 001 (16)-(18), reconstructed).

    ``e = xd - x``, ``s = e' + Lam e``; ``xi = basis(z)`` with ``z = [xd; xd']`` (FFB) or
    ``[x; x']`` (FB) (``xd`` or ``x`` alone with position premises);
    ``f_hat = theta_f.reshape(m, r) xi``; ``G_hat = sym(sum_l xi_l Theta_g[l])``;
    ``u_ff = G_hat^{-1} (xd'' - f_hat)`` (FFB) or ``G_hat^{-1} (xd'' + Lam e' - f_hat)``
    (FB); ``u_damp = (psi (e.e + s.s) + rho2^2/2 xi.xi) s``.

    Parameters
    ----------
    P : ndarray, shape (11 + 2 m^2,)
        Packed parameters (:func:`pack_parameters`).
    centers, sigmas, starts, idx : ndarray
        The rule base (see :func:`controllers.fuzzy.fuzzy_basis`), ``r`` rules.
    theta_f : ndarray, shape (m r,)
    Theta_g : ndarray, shape (r, m, m)
    w : ndarray, shape (5, m)
        Inputs ``xd, xd', xd'', x, x'``.
    sig : ndarray, shape (6, m)
        Output rows ``u, u_ff, u_hinf, u_damp, e, s``.
    xi : ndarray, shape (r,)
        Output: the basis functions.
    scal : ndarray, shape (3,)
        Output: ``tr(theta_f^T theta_f)``, ``tr(Theta_g^T Theta_g)``, ``lambda_min(G_hat)``.

    Returns
    -------
    int
        -1, or ``k m + i`` for the first non-finite input ``w[k, i]``; the outputs are
        then undefined.
    """
    m = w.shape[1]
    r = idx.shape[0]
    for k in range(5):
        for i in range(m):
            if not math.isfinite(w[k, i]):
                return k * m + i
    psi, rho2 = P[0], P[1]
    ffb = P[9] != 0.0
    position = P[10] != 0.0
    Lam = P[_NP:_NP + m * m].reshape((m, m))
    K = P[_NP + m * m:_NP + 2 * m * m].reshape((m, m))
    xd, xd_dot, xd_ddot, x, x_dot = w[0], w[1], w[2], w[3], w[4]
    e = np.empty(m)
    e_dot = np.empty(m)
    for i in range(m):
        e[i] = xd[i] - x[i]
        e_dot[i] = xd_dot[i] - x_dot[i]
    s = np.empty(m)
    for i in range(m):
        s[i] = e_dot[i] + dot(Lam[i], e)
    n_z = m if position else 2 * m
    z = np.empty(n_z)
    for i in range(m):
        z[i] = xd[i] if ffb else x[i]
        if not position:
            z[m + i] = xd_dot[i] if ffb else x_dot[i]
    fuzzy_basis(z, centers, sigmas, starts, idx, xi)
    G = np.zeros((m, m))
    for i in range(m):
        for j in range(m):
            acc = 0.0
            for l in range(r):
                acc += xi[l] * Theta_g[l, i, j]
            G[i, j] = acc
    G_hat = np.empty((m, m))
    for i in range(m):
        for j in range(m):
            G_hat[i, j] = 0.5 * (G[i, j] + G[j, i])
    rhs = np.empty(m)
    for i in range(m):
        f_hat = dot(theta_f[i * r:(i + 1) * r], xi)
        if ffb:
            rhs[i] = xd_ddot[i] - f_hat
        else:
            rhs[i] = xd_ddot[i] + dot(Lam[i], e_dot) - f_hat
    u_ff = solve(G_hat, rhs)
    eo_sq = dot(e, e) + dot(s, s)
    damp_gain = psi * eo_sq + 0.5 * rho2**2 * dot(xi, xi)
    for i in range(m):
        u_hinf = dot(K[i], s)
        u_damp = damp_gain * s[i]
        sig[0, i] = u_ff[i] + u_hinf + u_damp
        sig[1, i] = u_ff[i]
        sig[2, i] = u_hinf
        sig[3, i] = u_damp
        sig[4, i] = e[i]
        sig[5, i] = s[i]
    scal[0] = dot(theta_f, theta_f)
    flat = Theta_g.reshape(-1)
    sq = np.empty(flat.shape[0])
    for k in range(flat.shape[0]):
        sq[k] = flat[k] * flat[k]
    scal[1] = pairwise_sum(sq)
    scal[2] = sym_min_eig(G_hat)
    return -1


@kernel
def adaptive_fuzzy_adapt(
    P: np.ndarray, theta_f: np.ndarray, Theta_g: np.ndarray, s: np.ndarray, xi: np.ndarray,
    u_ff: np.ndarray, h: float, new_f: np.ndarray, new_g: np.ndarray,
) -> float:
    """One step of the update laws (seed 001 (25)-(26), reconstructed), signals held over ``h``.

    ``theta_f' = Proj(-gamma_f kron(s, xi))``, ``Theta_g[l]' = Proj(-gamma_g xi_l
    sym(s u_ff^T))`` by explicit Euler with smooth projection and radial safeguard
    (:func:`controllers.projection.projected_euler_flat`), then ``Theta_g[l]``
    symmetrised, projected onto ``lambda_min >= g_min`` where needed, and the stack shrunk
    towards ``g_min I`` until ``tr(Theta_g^T Theta_g) <= theta_bar_g``.

    Parameters
    ----------
    P : ndarray, shape (11 + 2 m^2,)
        Packed parameters (:func:`pack_parameters`).
    theta_f : ndarray, shape (m r,)
    Theta_g : ndarray, shape (r, m, m)
        Current parameters (not modified).
    s, u_ff : ndarray, shape (m,)
    xi : ndarray, shape (r,)
        Signals of the last control call.
    h : float
        Step length, s (> 0).
    new_f : ndarray, shape (m r,)
    new_g : ndarray, shape (r, m, m)
        Output: the new parameters (distinct from ``theta_f``, ``Theta_g``).

    Returns
    -------
    float
        The factor of the shrink towards ``g_min I`` (1.0: none was needed).
    """
    gamma_f, gamma_g, theta_bar_f, eps_f, theta_bar_g, eps_g, g_min = P[2], P[3], P[4], P[5], P[6], P[7], P[8]
    m = s.shape[0]
    r = xi.shape[0]
    rate_f = np.empty(m * r)
    for i in range(m):
        for l in range(r):
            rate_f[i * r + l] = -gamma_f * (s[i] * xi[l])
    new_f[:] = projected_euler_flat(theta_f, rate_f, h, theta_bar_f, eps_f)
    sym = np.empty((m, m))
    for i in range(m):
        for j in range(m):
            sym[i, j] = 0.5 * (s[i] * u_ff[j] + s[j] * u_ff[i])
    rate_g = np.empty((r, m, m))
    for l in range(r):
        wl = -gamma_g * xi[l]
        for i in range(m):
            for j in range(m):
                rate_g[l, i, j] = wl * sym[i, j]
    step = projected_euler_flat(Theta_g.reshape(-1), rate_g.reshape(-1), h, theta_bar_g, eps_g)
    tg0 = step.reshape((r, m, m))
    tg = new_g
    for l in range(r):
        for i in range(m):
            for j in range(m):
                tg[l, i, j] = 0.5 * (tg0[l, i, j] + tg0[l, j, i])
        if sym_min_eig(tg[l]) < g_min:
            tg[l] = project_min_eigenvalue_sym(tg[l].copy(), g_min)
    flat = tg.reshape(-1)
    n = flat.shape[0]
    tmp = np.empty(n)
    for k in range(n):
        tmp[k] = flat[k] * flat[k]
    if pairwise_sum(tmp) <= theta_bar_g:
        return 1.0
    # shrink towards C = (g_min I, ..., g_min I): a is the root of ||C + a D||^2 = theta_bar
    C = np.zeros((r, m, m))
    for l in range(r):
        for i in range(m):
            C[l, i, i] = g_min
    cf = C.reshape(-1)
    D = np.empty(n)
    for k in range(n):
        D[k] = flat[k] - cf[k]
    for k in range(n):
        tmp[k] = D[k] * D[k]
    a2 = pairwise_sum(tmp)
    for k in range(n):
        tmp[k] = cf[k] * D[k]
    b = pairwise_sum(tmp)
    for k in range(n):
        tmp[k] = cf[k] * cf[k]
    c0 = pairwise_sum(tmp) - theta_bar_g
    a = (-b + math.sqrt(b * b - a2 * c0)) / a2
    a = min(1.0, max(0.0, a))
    while True:
        for k in range(n):
            flat[k] = cf[k] + a * D[k]
            tmp[k] = flat[k] * flat[k]
        if not (pairwise_sum(tmp) > theta_bar_g and a > 0):
            break
        a = np.nextafter(a, 0.0) * (1.0 - 2.0**-52)
    return a


@kernel
def adaptive_fuzzy_step(
    P: np.ndarray, centers: np.ndarray, sigmas: np.ndarray, starts: np.ndarray, idx: np.ndarray,
    theta_f: np.ndarray, Theta_g: np.ndarray, last: np.ndarray, h: float,
    new_f: np.ndarray, new_g: np.ndarray, new_last: np.ndarray,
    w: np.ndarray, sig: np.ndarray, scal: np.ndarray,
) -> int:
    """One controller step: :func:`adaptive_fuzzy_adapt` over ``h``, then :func:`adaptive_fuzzy_control`.

    Parameters
    ----------
    P, centers, sigmas, starts, idx
        As for :func:`adaptive_fuzzy_control`.
    theta_f : ndarray, shape (m r,)
    Theta_g : ndarray, shape (r, m, m)
    last : ndarray, shape (2 m + r,)
        ``[s, u_ff, xi]`` of the last control (not modified).
    h : float
        Step length, s (> 0).
    new_f, new_g, new_last : ndarray
        Output: parameters after the step and ``[s, u_ff, xi]`` of the new control.
    w, sig, scal
        Inputs and outputs of the new control (see :func:`adaptive_fuzzy_control`).

    Returns
    -------
    int
        As :func:`adaptive_fuzzy_control`.
    """
    m = w.shape[1]
    r = idx.shape[0]
    adaptive_fuzzy_adapt(P, theta_f, Theta_g, last[0:m], last[2 * m:], last[m:2 * m], h, new_f, new_g)
    bad = adaptive_fuzzy_control(P, centers, sigmas, starts, idx, new_f, new_g, w, sig,
                                 new_last[2 * m:2 * m + r], scal)
    for i in range(m):
        new_last[i] = sig[5, i]
        new_last[m + i] = sig[1, i]
    return bad


def _is_spd(a: np.ndarray) -> bool:
    if not np.allclose(a, a.T, rtol=0.0, atol=1e-12 * max(1.0, float(np.max(np.abs(a))))):
        return False
    return bool(np.linalg.eigvalsh(0.5 * (a + a.T)).min() > 0)


@dataclass
class AdaptiveFuzzyConfig:
    """Configuration of :class:`AdaptiveFuzzyController`.

    Attributes
    ----------
    mode : {"ffb", "fb"}
        ``"ffb"``: premises ``[xd; xd']`` (proposed law); ``"fb"``: premises ``[x; x']``.
    m : int
        Number of inputs/outputs.
    Lam : ndarray, shape (m, m)
        Sliding-surface matrix (symmetric positive definite), ``s = e' + Lam e``.
    K : ndarray, shape (m, m)
        H-infinity gain (symmetric positive definite), e.g. ``design_hinf_gain(...).K``.
    psi : float
        Nonlinear damper gain (>= 0) on ``||eo||^2 s``.
    rho2 : float
        Corollary attenuation level (>= 0); term ``(rho2^2/2) xi^T xi s``.
    gamma_f, gamma_g : float
        Adaptation gains (>= 0).
    theta_bar_f, eps_f : float
        Projection ball of ``theta_f``: ``tr(theta_f^T theta_f) <= theta_bar_f``,
        ``theta_bar_f > eps_f > 0``.
    theta_bar_g, eps_g : float
        Projection ball of the stack ``Theta_g``.
    g_min : float
        Lower bound on ``lambda_min(Theta_g[l])`` and hence on ``lambda_min(G_hat)``, > 0.
    G0 : ndarray, shape (m, m)
        Initial rule consequent ``Theta_g[l](0)`` (symmetric positive definite,
        ``lambda_min(G0) >= g_min``).
    premises : {"default", "position"}
        ``"default"``: ``[xd; xd']`` (FFB) or ``[x; x']`` (FB), 2m premises;
        ``"position"``: ``xd`` (FFB) or ``x`` (FB) only, m premises (seed 001
        Example 2: three rules over ``(qd1, qd2)``).
    """

    mode: Literal["ffb", "fb"]
    m: int
    Lam: np.ndarray
    K: np.ndarray
    psi: float
    rho2: float
    gamma_f: float
    gamma_g: float
    theta_bar_f: float
    eps_f: float
    theta_bar_g: float
    eps_g: float
    g_min: float
    G0: np.ndarray
    premises: str = "default"

    def validate(self, n_rules: int | None = None) -> None:
        """Check the configuration; raise :class:`ParameterError` naming the field.

        Parameters
        ----------
        n_rules : int, optional
            Number of rules ``r``; if given, also checks that the initial ``Theta_g``
            lies strictly inside the inner ball, ``r ||G0||_F^2 < theta_bar_g - eps_g``
            (so ``c(Theta_g(0)) < 0`` as update law (10) of seed 000 requires).
        """
        if self.mode not in ("ffb", "fb"):
            raise ParameterError(f"mode must be 'ffb' or 'fb', got {self.mode!r}")
        if isinstance(self.m, bool) or int(self.m) != self.m or self.m < 1:
            raise ParameterError(f"m must be a positive integer, got {self.m}")
        m = int(self.m)
        for name in ("Lam", "K", "G0"):
            a = np.atleast_2d(np.asarray(getattr(self, name), dtype=float))
            if a.shape != (m, m):
                raise ParameterError(f"{name} must have shape ({m}, {m}), got {a.shape}")
            if not np.all(np.isfinite(a)):
                raise ParameterError(f"{name} must be finite")
            if not _is_spd(a):
                raise ParameterError(f"{name} must be symmetric positive definite")
        for name in ("psi", "rho2", "gamma_f", "gamma_g"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v >= 0):
                raise ParameterError(f"{name} must be finite and >= 0, got {v}")
        for tb, ep in (("theta_bar_f", "eps_f"), ("theta_bar_g", "eps_g")):
            t, e = float(getattr(self, tb)), float(getattr(self, ep))
            if not (math.isfinite(e) and e > 0):
                raise ParameterError(f"{ep} must be finite and > 0, got {e}")
            if not (math.isfinite(t) and t > e):
                raise ParameterError(f"{tb} must be finite and > {ep}={e}, got {t}")
        g_min = float(self.g_min)
        if not (math.isfinite(g_min) and g_min > 0):
            raise ParameterError(f"g_min must be finite and > 0, got {g_min}")
        g0 = np.atleast_2d(np.asarray(self.G0, dtype=float))
        lmin = float(np.linalg.eigvalsh(0.5 * (g0 + g0.T)).min())
        if lmin < g_min:
            raise ParameterError(
                f"G0 must satisfy lambda_min(G0) >= g_min={g_min}, got {lmin:.6g}"
            )
        if n_rules is not None:
            tr0 = n_rules * float(np.sum(g0 * g0))
            limit = float(self.theta_bar_g) - float(self.eps_g)
            if not tr0 < limit:
                raise ParameterError(
                    f"theta_bar_g too small: initial tr(Theta_g^T Theta_g) = r*||G0||_F^2 = "
                    f"{tr0:.6g} must be < theta_bar_g - eps_g = {limit:.6g} (r={n_rules})"
                )


@dataclass
class ControlOutput:
    """Signals of one :meth:`AdaptiveFuzzyController.control` call.

    Attributes
    ----------
    u, u_ff, u_hinf, u_damp : ndarray, shape (m,)
        Total control and its feed-forward, H-infinity and damper parts
        (``u = u_ff + u_hinf + u_damp``; seed 001 Fig. 8).
    e, s : ndarray, shape (m,)
        Tracking error ``xd - x`` and sliding variable ``e' + Lam e``.
    xi : ndarray, shape (r,)
        Fuzzy basis functions used.
    theta_norm_sq_f : float
        ``tr(theta_f^T theta_f)``.
    theta_norm_sq_g : float
        ``tr(Theta_g^T Theta_g)`` summed over rules.
    g_hat_min_eig : float
        ``lambda_min(G_hat)`` (seed 001 Fig. 7b).
    """

    u: np.ndarray
    u_ff: np.ndarray
    u_hinf: np.ndarray
    u_damp: np.ndarray
    e: np.ndarray
    s: np.ndarray
    xi: np.ndarray
    theta_norm_sq_f: float
    theta_norm_sq_g: float
    g_hat_min_eig: float


_STATE_KEYS = ("theta_f", "Theta_g", "last_s", "last_xi", "last_u_ff", "has_last")


class AdaptiveFuzzyController:
    """FFB adaptive fuzzy controller of seed 001 (and its FB baseline).

    Call order per controller step: :meth:`control` (computes ``u`` from the current
    parameters and remembers ``s``, ``xi``, ``u_ff``), then :meth:`adapt` with the step
    length (integrates the update laws over the step with those signals held).

    Parameters
    ----------
    config : AdaptiveFuzzyConfig
        Validated (together with ``rule_base.n_rules``) on construction; copied.
    rule_base : RuleBase
        Rule base with ``2m`` premises (``[xd; xd']`` for FFB, ``[x; x']`` for FB).
    """

    def __init__(self, config: AdaptiveFuzzyConfig, rule_base: RuleBase) -> None:
        cfg = copy.deepcopy(config)
        for name in ("Lam", "K", "G0"):
            setattr(cfg, name, np.atleast_2d(np.asarray(getattr(cfg, name), dtype=float)))
        cfg.validate(n_rules=rule_base.n_rules)
        if cfg.premises not in ("default", "position"):
            raise ParameterError(f"premises must be 'default' or 'position', got {cfg.premises!r}")
        n_prem = 2 * cfg.m if cfg.premises == "default" else cfg.m
        if rule_base.n_premises != n_prem:
            names = {("ffb", "default"): "[xd; xd_dot]", ("fb", "default"): "[x; x_dot]",
                     ("ffb", "position"): "xd", ("fb", "position"): "x"}[(cfg.mode, cfg.premises)]
            raise ParameterError(
                f"rule_base must have {n_prem} premises ({names}), got {rule_base.n_premises}"
            )
        self._cfg = cfg
        self._rb = rule_base
        self._m = int(cfg.m)
        self._r = int(rule_base.n_rules)
        self._Lam = 0.5 * (cfg.Lam + cfg.Lam.T)
        self._K = 0.5 * (cfg.K + cfg.K.T)
        self._G0 = 0.5 * (cfg.G0 + cfg.G0.T)
        self._P = pack_parameters(cfg, self._Lam, self._K)
        self._rb_arrays = rule_base.kernel_arrays
        self.reset()

    # ------------------------------------------------------------------ properties
    @property
    def config(self) -> AdaptiveFuzzyConfig:
        """A copy of the configuration."""
        return copy.deepcopy(self._cfg)

    @property
    def rule_base(self) -> RuleBase:
        """The rule base."""
        return self._rb

    @property
    def n_parameters(self) -> int:
        """Number of adapted parameters, ``m r + r m^2``."""
        return self._m * self._r + self._r * self._m * self._m

    @property
    def theta_f(self) -> np.ndarray:
        """Copy of ``theta_f``, shape (m r,)."""
        return self._theta_f.copy()

    @property
    def Theta_g(self) -> np.ndarray:
        """Copy of ``Theta_g``, shape (r, m, m)."""
        return self._Theta_g.copy()

    # ------------------------------------------------------------------ lifecycle
    def reset(self) -> None:
        """Restore the initial parameters ``theta_f = 0``, ``Theta_g[l] = G0``."""
        self._theta_f = np.zeros(self._m * self._r)
        self._Theta_g = np.ascontiguousarray(np.repeat(self._G0[None, :, :], self._r, axis=0))
        #: ``[s, u_ff, xi]`` of the last control, shape (2 m + r,), or None before the first
        self._last: np.ndarray | None = None

    def _vec(self, name: str, value: np.ndarray | float) -> np.ndarray:
        a = np.asarray(value, dtype=float).reshape(-1)
        if a.shape != (self._m,):
            raise ControllerError(f"input {name} must have shape ({self._m},), got {a.shape}")
        return a

    def g_hat(self, xi: np.ndarray) -> np.ndarray:
        """``G_hat = sum_l xi_l Theta_g[l]``, shape (m, m), for basis ``xi`` (r,)."""
        g = np.tensordot(np.asarray(xi, dtype=float), self._Theta_g, axes=(0, 0))
        return 0.5 * (g + g.T)

    def _raise_bad_input(self, bad: int, w: np.ndarray) -> None:
        k, i = divmod(bad, self._m)
        raise ControllerError(f"input {_INPUTS[k]}[{i}] is not finite ({w[k, i]})")

    def control_into(self, w: np.ndarray, sig: np.ndarray, scal: np.ndarray) -> None:
        """:meth:`control` with the inputs stacked and the outputs written into arrays.

        Parameters
        ----------
        w : ndarray, shape (5, m), C-contiguous float
            ``xd, xd', xd'', x, x'``.
        sig : ndarray, shape (6, m)
            Output rows ``u, u_ff, u_hinf, u_damp, e, s``.
        scal : ndarray, shape (3,)
            Output: ``tr(theta_f^T theta_f)``, ``tr(Theta_g^T Theta_g)``, ``lambda_min(G_hat)``.

        Raises
        ------
        ControllerError
            A non-finite input (nothing is changed then).
        """
        m, r = self._m, self._r
        last = np.empty(2 * m + r)
        centers, sigmas, starts, idx = self._rb_arrays
        bad = adaptive_fuzzy_control(self._P, centers, sigmas, starts, idx, self._theta_f, self._Theta_g,
                                     w, sig, last[2 * m:], scal)
        if bad >= 0:
            self._raise_bad_input(bad, w)
        last[:m] = sig[5]
        last[m:2 * m] = sig[1]
        self._last = last

    def step_into(self, h: float, w: np.ndarray, sig: np.ndarray, scal: np.ndarray) -> None:
        """:meth:`adapt` over ``h`` then :meth:`control_into`, in one kernel call.

        Equal, bit for bit, to ``adapt(h)`` followed by ``control(...)``; on a non-finite
        input nothing is changed (the parameters stay those before the step).

        Parameters
        ----------
        h : float
            Step length, s (> 0, finite).
        w, sig, scal : ndarray
            As for :meth:`control_into`.

        Raises
        ------
        ControllerError
            No control computed yet, or a non-finite input.
        """
        if self._last is None:
            raise ControllerError("adapt() called before control(): no signals to adapt on")
        new_f = np.empty_like(self._theta_f)
        new_g = np.empty_like(self._Theta_g)
        new_last = np.empty_like(self._last)
        centers, sigmas, starts, idx = self._rb_arrays
        bad = adaptive_fuzzy_step(self._P, centers, sigmas, starts, idx, self._theta_f, self._Theta_g,
                                  self._last, h, new_f, new_g, new_last, w, sig, scal)
        if bad >= 0:
            self._raise_bad_input(bad, w)
        self._theta_f, self._Theta_g, self._last = new_f, new_g, new_last

    def control(
        self,
        xd: np.ndarray,
        xd_dot: np.ndarray,
        xd_ddot: np.ndarray,
        x: np.ndarray,
        x_dot: np.ndarray,
    ) -> ControlOutput:
        """Compute the control ``u = u_ff + K s + u_damp`` (seed 001 (16)-(18), reconstructed).

        Does not change the parameters; remembers ``s``, ``xi`` and ``u_ff`` for the next
        :meth:`adapt`. The law is :func:`adaptive_fuzzy_control`.

        Parameters
        ----------
        xd, xd_dot, xd_ddot : ndarray, shape (m,)
            Desired position, velocity, acceleration.
        x, x_dot : ndarray, shape (m,)
            Measured state.

        Returns
        -------
        ControlOutput

        Raises
        ------
        ControllerError
            Wrong shape or non-finite entry in any input.
        """
        w = np.empty((5, self._m))
        for k, (name, v) in enumerate(zip(_INPUTS, (xd, xd_dot, xd_ddot, x, x_dot), strict=True)):
            w[k] = self._vec(name, v)
        sig = np.empty((6, self._m))
        scal = np.empty(3)
        self.control_into(w, sig, scal)
        assert self._last is not None
        return ControlOutput(
            u=sig[0], u_ff=sig[1], u_hinf=sig[2], u_damp=sig[3], e=sig[4], s=sig[5],
            xi=self._last[2 * self._m:].copy(),
            theta_norm_sq_f=float(scal[0]), theta_norm_sq_g=float(scal[1]), g_hat_min_eig=float(scal[2]),
        )

    def adapt(self, h: float) -> None:
        """Integrate the update laws (seed 001 (25)-(26), reconstructed) over ``h``.

        Uses the signals of the last :meth:`control` call, held over the step
        (explicit Euler, smooth projection, radial safeguard, eigenvalue projection;
        see the module docstring and :func:`adaptive_fuzzy_adapt`). The parameter arrays
        are replaced, never modified in place.

        Parameters
        ----------
        h : float
            Step length in seconds, >= 0.

        Raises
        ------
        ControllerError
            If :meth:`control` has not been called since construction/reset.
        ParameterError
            If ``h`` is negative or not finite.
        """
        if self._last is None:
            raise ControllerError("adapt() called before control(): no signals to adapt on")
        if not (math.isfinite(h) and h >= 0):
            raise ParameterError(f"step h must be finite and >= 0, got {h}")
        if h == 0:
            return
        m = self._m
        new_f = np.empty_like(self._theta_f)
        new_g = np.empty_like(self._Theta_g)
        last = self._last
        shrink = adaptive_fuzzy_adapt(self._P, self._theta_f, self._Theta_g, last[:m], last[2 * m:],
                                      last[m:2 * m], float(h), new_f, new_g)
        if shrink != 1.0:
            logger.debug("Theta_g shrunk towards g_min I by factor %.6g", shrink)
        self._theta_f, self._Theta_g = new_f, new_g

    def snapshot(self) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """The current state by reference (cheap: the arrays are replaced, never mutated)."""
        return self._theta_f, self._Theta_g, self._last

    def restore(self, snap: tuple[np.ndarray, np.ndarray, np.ndarray | None]) -> None:
        """Return to a :meth:`snapshot`."""
        self._theta_f, self._Theta_g, self._last = snap

    # ------------------------------------------------------------------ state
    def get_state(self) -> dict[str, np.ndarray]:
        """Deep copy of everything the controller carries between steps.

        Returns
        -------
        dict of str to ndarray
            ``theta_f`` (m r,), ``Theta_g`` (r, m, m), ``last_s`` (m,), ``last_xi`` (r,),
            ``last_u_ff`` (m,) (NaN-filled if no control yet) and ``has_last`` (0-d bool).
        """
        last = self._last
        m = self._m
        if last is None:
            last = np.full(2 * m + self._r, np.nan)
        return {
            "theta_f": self._theta_f.copy(),
            "Theta_g": self._Theta_g.copy(),
            "last_s": last[:m].copy(),
            "last_xi": last[2 * m:].copy(),
            "last_u_ff": last[m:2 * m].copy(),
            "has_last": np.array(self._last is not None),
        }

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        """Restore a state produced by :meth:`get_state` (deep copies are taken).

        Raises
        ------
        ParameterError
            Missing key or wrong shape (the message names the key).
        """
        shapes = {
            "theta_f": (self._m * self._r,),
            "Theta_g": (self._r, self._m, self._m),
            "last_s": (self._m,),
            "last_xi": (self._r,),
            "last_u_ff": (self._m,),
            "has_last": (),
        }
        arrays: dict[str, np.ndarray] = {}
        for key in _STATE_KEYS:
            if key not in state:
                raise ParameterError(f"state is missing key {key!r}")
            a = np.array(state[key], dtype=bool if key == "has_last" else float)
            if a.shape != shapes[key]:
                raise ParameterError(
                    f"state[{key!r}] must have shape {shapes[key]}, got {a.shape}"
                )
            arrays[key] = a
        for key in ("theta_f", "Theta_g"):
            if not np.all(np.isfinite(arrays[key])):
                raise ParameterError(f"state[{key!r}] must be finite")
        self._theta_f = np.ascontiguousarray(arrays["theta_f"])
        self._Theta_g = np.ascontiguousarray(arrays["Theta_g"])
        if bool(arrays["has_last"]):
            self._last = np.concatenate([arrays["last_s"], arrays["last_u_ff"], arrays["last_xi"]])
        else:
            self._last = None
