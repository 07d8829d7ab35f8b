"""Continuous-time reference of the whole seed 002 loop (plant, kinematic law, adaptation,
differentiator filter, torque law), integrated by ``scipy.integrate.solve_ivp``.

Written from the paper's equations, independently of ``controllers.car`` and
``fmus.diff_drive_car`` (only the numbers are shared): the co-simulated loop is checked
against it, not against itself.

State (14): pose ``x, y, phi``; wheel speeds ``wr, wl`` (8)-(9); kinematic estimates
``a, beta`` (41); dynamic estimates ``p1, p2, p3`` and ``theta1, theta2`` (56); the
differentiator filter state ``z`` (2) with ``eta_c'_est = (eta_c - z) / tau_f`` and
``z' = (eta_c - z) / tau_f`` (the continuous form of the FMU's filtered difference).
With ``derivative = "exact"`` the torque law and (56) use the exact ``eta_c'`` instead, by
the chain rule through (24), (41) and (48) along the error dynamics
``ex' = w ey - v + ur cos(e_phi)``, ``ey' = -w ex + ur sin(e_phi)``, ``e_phi' = -w`` (``w``
the car's turn rate, reference turn rate 0); ``z`` then integrates it (``z = eta_c``).
The pose fed back is the true pose and the wheel speeds are exact (no sensor noise).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

__all__ = ["LoopConfig", "loop_signals", "simulate_continuous"]

# LABMATE (seed 002 (8)-(9)): b, r, d, mc, mw, Ic, Iw, Im
_B, _R, _D, _MC, _MW, _IC, _IW, _IM = 0.75, 0.15, 0.3, 30.0, 1.0, 15.6, 0.005, 0.0025
_C = _R / (2 * _B)
_M = _MC + 2 * _MW
_I = _MC * _D ** 2 + _IC + 2 * _MW * _B ** 2 + 2 * _IM
P_TRUE = np.array([_B ** 2 * _C ** 2 * _M + _C ** 2 * _I + _IW, _B ** 2 * _C ** 2 * _M - _C ** 2 * _I,
                   2 * _B * _C ** 3 * _D * _MC])


@dataclass(frozen=True)
class LoopConfig:
    """Parameters of the reference loop (the paper's printed values by default)."""

    pose0: tuple[float, float, float] = (-30.0, 20.0, 5.68)
    ref_pose0: tuple[float, float, float] = (0.0, 0.0, 3.48)
    ur: float = 1.0
    k: float = 5.0  # gain k of (65) / (66)
    gains: str = "constant"  # "constant" (65), "linear" (66) or "custom" (gain_fn)
    gain_fn: Callable[[float, float, float], tuple[float, float, float]] | None = None
    gamma: float = 0.005
    delta: float = 20.75
    Kd: float = 5.0
    C: float = 5.0
    L: float = 0.01
    tau_f: float = 0.01
    derivative: str = "filter"  # "filter" (tau_f) or "exact" (chain rule, constant or linear gains)
    start_fraction: float = 0.8  # starting estimates as a fraction of the true values


def _gains(cfg: LoopConfig, ex: float, ey: float, ephi: float) -> tuple[float, float, float]:
    if cfg.gains == "constant":
        return cfg.k, cfg.k, cfg.k
    if cfg.gains == "linear":
        return cfg.k * abs(ex), cfg.k * abs(ey), cfg.k * abs(ephi)
    if cfg.gain_fn is None:
        raise ValueError("gains = 'custom' needs gain_fn")
    kx, ky, kf = cfg.gain_fn(ex, ey, ephi)
    return float(kx), float(ky), float(kf)


def _rhs(t: float, s: np.ndarray, cfg: LoopConfig, signals: bool = False) -> np.ndarray:
    x, y, phi, wr, wl, a, beta, p1, p2, p3, t1, t2, z1, z2 = s
    xr0, yr0, phr = cfg.ref_pose0
    xr, yr = xr0 + cfg.ur * t * math.cos(phr), yr0 + cfg.ur * t * math.sin(phr)
    dx, dy = xr - x, yr - y
    ex = math.cos(phi) * dx + math.sin(phi) * dy
    ey = -math.sin(phi) * dx + math.cos(phi) * dy
    ephi = phr - phi
    kx, ky, kf = _gains(cfg, ex, ey, ephi)
    uc = cfg.ur * math.cos(ephi) + kx * ex  # (24), vr = 0
    vc = cfg.ur * (ky * ey + kf * math.sin(ephi))
    ecr, ecl = a * uc + beta * vc, a * uc - beta * vc  # (48)
    a_dot = cfg.gamma * ex * uc  # (41)
    b_dot = cfg.delta * vc * math.sin(ephi) / ky if ky > 1e-9 else 0.0
    if cfg.derivative == "exact":
        v, om = _C * _B * (wr + wl), _C * (wr - wl)
        dex, dey, dephi = om * ey - v + cfg.ur * math.cos(ephi), -om * ex + cfg.ur * math.sin(ephi), -om
        if cfg.gains == "constant":
            dkx = dky = dkf = 0.0
        elif cfg.gains == "linear":
            dkx, dky, dkf = (cfg.k * math.copysign(1.0, e) * de if e != 0 else 0.0
                             for e, de in ((ex, dex), (ey, dey), (ephi, dephi)))
        else:
            raise ValueError("derivative = 'exact' needs constant or linear gains")
        duc = -cfg.ur * math.sin(ephi) * dephi + dkx * ex + kx * dex
        dvc = cfg.ur * (dky * ey + ky * dey + dkf * math.sin(ephi) + kf * math.cos(ephi) * dephi)
        dcr = a_dot * uc + a * duc + b_dot * vc + beta * dvc
        dcl = a_dot * uc + a * duc - b_dot * vc - beta * dvc
    else:
        dcr, dcl = (ecr - z1) / cfg.tau_f, (ecl - z2) / cfg.tau_f
    er, el = wr - ecr, wl - ecl
    w = wr - wl
    sk = math.sin(ephi) / max(ky, 1e-9)
    # torque law (56): tau = -Kd eta~ + Y p_hat - (dV1/dq S_hat)^T
    tr = -cfg.Kd * er + dcr * p1 + dcl * p2 + w * ecl * p3 + ex * t1 + sk * t2
    tl = -cfg.Kd * el + dcl * p1 + dcr * p2 - w * ecr * p3 + ex * t1 - sk * t2
    # plant (9): Mbar eta' + Vbar eta = tau
    q1, q2, q3 = P_TRUE
    k3 = q3 * w
    r1, r2 = tr - k3 * wl, tl + k3 * wr
    det = q1 * q1 - q2 * q2
    dwr, dwl = (q1 * r1 - q2 * r2) / det, (-q2 * r1 + q1 * r2) / det
    if signals:
        return np.array([ex, ey, ephi, tr, tl])
    v, om = _C * _B * (wr + wl), _C * (wr - wl)
    return np.array([
        v * math.cos(phi), v * math.sin(phi), om, dwr, dwl,
        a_dot, b_dot,  # (41)
        -cfg.C * (dcr * er + dcl * el), -cfg.C * (dcl * er + dcr * el),
        -cfg.C * (w * ecl * er - w * ecr * el),
        cfg.L * (-ex * er - ex * el), cfg.L * (-sk * er + sk * el),
        dcr, dcl,
    ])


def initial_state(cfg: LoopConfig) -> np.ndarray:
    """Car at ``pose0`` at rest; estimates at ``start_fraction`` of the true values; the
    filter state at the first command (zero estimated derivative, as the FMU starts)."""
    f = cfg.start_fraction
    a0, b0 = f / _R, f * _B / _R
    p0 = f * np.array([0.3793, -0.0143, 0.0135])
    th0 = f * np.array([0.075, 0.1])
    s = np.concatenate([np.array(cfg.pose0), np.zeros(2), [a0, b0], p0, th0, np.zeros(2)])
    x, y, phi = cfg.pose0
    xr, yr, phr = cfg.ref_pose0
    ex = math.cos(phi) * (xr - x) + math.sin(phi) * (yr - y)
    ey = -math.sin(phi) * (xr - x) + math.cos(phi) * (yr - y)
    kx, ky, kf = _gains(cfg, ex, ey, phr - phi)
    uc = cfg.ur * math.cos(phr - phi) + kx * ex
    vc = cfg.ur * (ky * ey + kf * math.sin(phr - phi))
    s[12:14] = [a0 * uc + b0 * vc, a0 * uc - b0 * vc]
    return s


def simulate_continuous(cfg: LoopConfig, t_eval: np.ndarray, *, rtol: float = 1e-10,
                        atol: float = 1e-10, method: str = "DOP853") -> np.ndarray:
    """States (len(t_eval), 14) of the continuous loop from :func:`initial_state`."""
    sol = solve_ivp(_rhs, (0.0, float(t_eval[-1])), initial_state(cfg), method=method, t_eval=t_eval,
                    rtol=rtol, atol=atol, args=(cfg,))
    if not sol.success:
        raise RuntimeError(sol.message)
    return sol.y.T


def loop_signals(cfg: LoopConfig, t: np.ndarray, states: np.ndarray) -> np.ndarray:
    """``[ex, ey, e_phi, tau_r, tau_l]`` (len(t), 5) along a solution (true errors)."""
    return np.array([_rhs(float(ti), si, cfg, True) for ti, si in zip(t, states, strict=True)])
