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
"""

from __future__ import annotations

import copy
import logging
import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from .errors import ControllerError, ParameterError
from .fuzzy import RuleBase
from .projection import project_min_eigenvalue, projected_euler_step

__all__ = [
    "AdaptiveFuzzyConfig",
    "AdaptiveFuzzyController",
    "ControlOutput",
]

logger = logging.getLogger(__name__)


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
        self._Theta_g = np.repeat(self._G0[None, :, :], self._r, axis=0)
        self._last_s: np.ndarray | None = None
        self._last_xi: np.ndarray | None = None
        self._last_u_ff: np.ndarray | None = None

    def _vec(self, name: str, value: np.ndarray | float) -> np.ndarray:
        a = np.asarray(value, dtype=float).reshape(-1)
        if a.shape != (self._m,):
            raise ControllerError(f"input {name} must have shape ({self._m},), got {a.shape}")
        bad = np.flatnonzero(~np.isfinite(a))
        if bad.size:
            i = int(bad[0])
            raise ControllerError(f"input {name}[{i}] is not finite ({a[i]})")
        return a

    def g_hat(self, xi: np.ndarray) -> np.ndarray:
        """``G_hat = sum_l xi_l Theta_g[l]``, shape (m, m), for basis ``xi`` (r,)."""
        g = np.tensordot(np.asarray(xi, dtype=float), self._Theta_g, axes=(0, 0))
        return 0.5 * (g + g.T)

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
        :meth:`adapt`.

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
        xd_ = self._vec("xd", xd)
        xdd = self._vec("xd_dot", xd_dot)
        xddd = self._vec("xd_ddot", xd_ddot)
        x_ = self._vec("x", x)
        xdot = self._vec("x_dot", x_dot)
        cfg = self._cfg
        e = xd_ - x_
        e_dot = xdd - xdot
        s = e_dot + self._Lam @ e
        if cfg.premises == "position":
            z = xd_ if cfg.mode == "ffb" else x_
        else:
            z = np.concatenate([xd_, xdd]) if cfg.mode == "ffb" else np.concatenate([x_, xdot])
        xi = self._rb.basis(z)
        # Yd @ theta_f with Yd = block_regressor(xi, m), without forming Yd.
        f_hat = self._theta_f.reshape(self._m, self._r) @ xi
        G_hat = self.g_hat(xi)
        rhs = xddd - f_hat if cfg.mode == "ffb" else xddd + self._Lam @ e_dot - f_hat
        u_ff = np.linalg.solve(G_hat, rhs)
        u_hinf = self._K @ s
        eo_sq = float(e @ e + s @ s)
        damp_gain = float(cfg.psi) * eo_sq + 0.5 * float(cfg.rho2) ** 2 * float(xi @ xi)
        u_damp = damp_gain * s
        u = u_ff + u_hinf + u_damp
        self._last_s = s.copy()
        self._last_xi = xi.copy()
        self._last_u_ff = u_ff.copy()
        return ControlOutput(
            u=u, u_ff=u_ff, u_hinf=u_hinf, u_damp=u_damp, e=e, s=s, xi=xi,
            theta_norm_sq_f=float(self._theta_f @ self._theta_f),
            theta_norm_sq_g=float(np.sum(self._Theta_g * self._Theta_g)),
            g_hat_min_eig=float(np.linalg.eigvalsh(G_hat).min()),
        )

    def adapt(self, h: float) -> None:
        """Integrate the update laws (seed 001 (25)-(26), reconstructed) over ``h``.

        Uses the signals of the last :meth:`control` call, held over the step
        (explicit Euler, smooth projection, radial safeguard, eigenvalue projection;
        see the module docstring).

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
        if self._last_s is None or self._last_xi is None or self._last_u_ff is None:
            raise ControllerError("adapt() called before control(): no signals to adapt on")
        if not (math.isfinite(h) and h >= 0):
            raise ParameterError(f"step h must be finite and >= 0, got {h}")
        if h == 0:
            return
        cfg = self._cfg
        s, xi, u_ff = self._last_s, self._last_xi, self._last_u_ff
        # Yd^T s with Yd = block_regressor(xi, m) equals kron(s, xi).
        rate_f = -float(cfg.gamma_f) * np.outer(s, xi).reshape(-1)
        self._theta_f = projected_euler_step(
            self._theta_f, rate_f, h, float(cfg.theta_bar_f), float(cfg.eps_f)
        )
        su = np.outer(s, u_ff)
        sym = 0.5 * (su + su.T)
        rate_g = -float(cfg.gamma_g) * xi[:, None, None] * sym[None, :, :]
        tg = projected_euler_step(
            self._Theta_g, rate_g, h, float(cfg.theta_bar_g), float(cfg.eps_g)
        )
        g_min = float(cfg.g_min)
        tg = 0.5 * (tg + np.transpose(tg, (0, 2, 1)))
        low = np.flatnonzero(np.linalg.eigvalsh(tg)[:, 0] < g_min)
        for l in low:
            tg[l] = project_min_eigenvalue(tg[l], g_min)
        self._Theta_g = self._shrink_into_ball(tg, float(cfg.theta_bar_g), g_min)

    def _shrink_into_ball(self, tg: np.ndarray, theta_bar: float, g_min: float) -> np.ndarray:
        """Shrink the stack towards ``g_min I`` until ``sum(tg**2) <= theta_bar``.

        ``C = (g_min I, ..., g_min I)`` satisfies both constraints
        (``r m g_min^2 < theta_bar`` follows from the validated initial condition), and
        ``C + a (tg - C)``, ``a`` in [0, 1], keeps every ``lambda_min >= g_min``
        (convexity); ``a`` is the root of ``||C + a D||^2 = theta_bar``.
        """
        nsq = float(np.sum(tg * tg))
        if nsq <= theta_bar:
            return tg
        C = np.repeat((g_min * np.eye(self._m))[None], self._r, axis=0)
        D = tg - C
        a2 = float(np.sum(D * D))
        b = float(np.sum(C * D))
        c0 = float(np.sum(C * C)) - theta_bar
        a = (-b + math.sqrt(b * b - a2 * c0)) / a2
        a = min(1.0, max(0.0, a))
        out = C + a * D
        while float(np.sum(out * out)) > theta_bar and a > 0:
            a = math.nextafter(a, 0.0) * (1.0 - 2.0**-52)
            out = C + a * D
        logger.debug("Theta_g shrunk towards g_min I by factor %.6g", a)
        return out

    # ------------------------------------------------------------------ state
    def get_state(self) -> dict[str, np.ndarray]:
        """Deep copy of everything the controller carries between steps.

        Returns
        -------
        dict of str to ndarray
            ``theta_f`` (m r,), ``Theta_g`` (r, m, m), ``last_s`` (m,), ``last_xi`` (r,),
            ``last_u_ff`` (m,) (NaN-filled if no control yet) and ``has_last`` (0-d bool).
        """
        has = self._last_s is not None
        nan_m = np.full(self._m, np.nan)
        return {
            "theta_f": self._theta_f.copy(),
            "Theta_g": self._Theta_g.copy(),
            "last_s": self._last_s.copy() if has else nan_m.copy(),
            "last_xi": self._last_xi.copy() if has else np.full(self._r, np.nan),
            "last_u_ff": self._last_u_ff.copy() if has else nan_m.copy(),
            "has_last": np.array(has),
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
        self._theta_f = arrays["theta_f"]
        self._Theta_g = arrays["Theta_g"]
        if bool(arrays["has_last"]):
            self._last_s = arrays["last_s"]
            self._last_xi = arrays["last_xi"]
            self._last_u_ff = arrays["last_u_ff"]
        else:
            self._last_s = self._last_xi = self._last_u_ff = None
