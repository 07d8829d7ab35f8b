"""Non-holonomic differential-drive car (seed 002 (8)-(9), LABMATE parameters).

State ``[x, y, phi, wr, wl]``: pose and wheel speeds ``eta = [wr, wl]`` (rad/s).
Kinematics (8): ``x' = c b (wr + wl) cos phi``, ``y' = c b (wr + wl) sin phi + slip``,
``phi' = c (wr - wl)`` with ``c = r / (2 b)``; ``slip`` is a lateral disturbance
velocity along the world y axis (the paper's y steps).
Dynamics (9): ``Mbar eta' + Vbar eta = tau`` with
``Mbar = [[b^2 c^2 m + c^2 I + Iw, b^2 c^2 m - c^2 I], [b^2 c^2 m - c^2 I, b^2 c^2 m + c^2 I + Iw]]``,
``Vbar = 2 b c^3 d mc (wr - wl) [[0, 1], [-1, 0]]``, ``m = mc + 2 mw``,
``I = mc d^2 + Ic + 2 mw b^2 + 2 Im``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["CarIntegrator", "CarParams", "mass_matrix", "coriolis", "rhs", "p_vector"]


@dataclass(frozen=True)
class CarParams:
    """LABMATE parameters (seed 002): b = 0.75 m, r = 0.15 m, d = 0.3 m, masses and inertias."""

    b: float = 0.75
    r: float = 0.15
    d: float = 0.3
    mc: float = 30.0
    mw: float = 1.0
    Ic: float = 15.6
    Iw: float = 0.005
    Im: float = 0.0025

    @property
    def c(self) -> float:
        return self.r / (2.0 * self.b)

    @property
    def m(self) -> float:
        return self.mc + 2.0 * self.mw

    @property
    def I(self) -> float:  # noqa: E743 - the paper's symbol
        return self.mc * self.d ** 2 + self.Ic + 2.0 * self.mw * self.b ** 2 + 2.0 * self.Im


def p_vector(a: CarParams) -> np.ndarray:
    """``p = [b^2 c^2 m + c^2 I + Iw, b^2 c^2 m - c^2 I, 2 b c^3 d mc]`` with ``Y p = Mbar eta' + Vbar eta``."""
    b, c = a.b, a.c
    return np.array([b * b * c * c * a.m + c * c * a.I + a.Iw, b * b * c * c * a.m - c * c * a.I,
                     2.0 * b * c ** 3 * a.d * a.mc])


def mass_matrix(a: CarParams) -> np.ndarray:
    """``Mbar`` (2, 2)."""
    p = p_vector(a)
    return np.array([[p[0], p[1]], [p[1], p[0]]])


def coriolis(eta: np.ndarray, a: CarParams) -> np.ndarray:
    """``Vbar(eta)`` (2, 2)."""
    return p_vector(a)[2] * (eta[0] - eta[1]) * np.array([[0.0, 1.0], [-1.0, 0.0]])


def rhs(t: float, x: np.ndarray, u: np.ndarray, a: CarParams) -> np.ndarray:
    """``x' = f(t, x, u, params)``, ``x = [x, y, phi, wr, wl]``, ``u = [tau_r, tau_l, slip]``."""
    eta = x[3:]
    v = a.c * a.b * (eta[0] + eta[1])
    w = a.c * (eta[0] - eta[1])
    eta_dot = np.linalg.solve(mass_matrix(a), u[:2] - coriolis(eta, a) @ eta)
    return np.array([v * np.cos(x[2]), v * np.sin(x[2]) + u[2], w, eta_dot[0], eta_dot[1]])


class CarIntegrator:
    """RK4 of (8)-(9) on plain floats, the constants of ``Mbar`` and ``Vbar`` precomputed.

    The same scheme as ``rk4_integrate(rhs, ...)`` (equal to rounding, tested); written
    out for the 10 kHz step of the car scenarios, where numpy's per-call overhead on
    five-element arrays and a 2x2 solve (about 150 microseconds per step) dominated.
    """

    def __init__(self, a: CarParams) -> None:
        p1, p2, p3 = (float(v) for v in p_vector(a))
        det = p1 * p1 - p2 * p2
        if not det > 0:
            raise ValueError(f"mass matrix not positive definite (p1 = {p1}, p2 = {p2})")
        self.i11, self.i12 = p1 / det, -p2 / det  # Mbar^-1 = [[i11, i12], [i12, i11]]
        self.p3 = p3
        self.cb = a.c * a.b
        self.c = a.c

    def _f(self, phi: float, wr: float, wl: float, tr: float, tl: float, slip: float
           ) -> tuple[float, float, float, float, float]:
        v = self.cb * (wr + wl)
        w = self.c * (wr - wl)
        k = self.p3 * (wr - wl)  # Vbar eta = k [wl, -wr]
        r1, r2 = tr - k * wl, tl + k * wr
        return (v * math.cos(phi), v * math.sin(phi) + slip, w,
                self.i11 * r1 + self.i12 * r2, self.i12 * r1 + self.i11 * r2)

    def integrate(self, x: np.ndarray, tau_r: float, tau_l: float, slip: float, h: float, n_sub: int) -> np.ndarray:
        """State ``[x, y, phi, wr, wl]`` after ``h`` s with ``n_sub`` RK4 substeps, inputs held."""
        X, Y, P, R, L = (float(v) for v in x)
        hs = h / n_sub
        f = self._f
        for _ in range(n_sub):
            a1, b1, c1, d1, e1 = f(P, R, L, tau_r, tau_l, slip)
            g = 0.5 * hs
            a2, b2, c2, d2, e2 = f(P + g * c1, R + g * d1, L + g * e1, tau_r, tau_l, slip)
            a3, b3, c3, d3, e3 = f(P + g * c2, R + g * d2, L + g * e2, tau_r, tau_l, slip)
            a4, b4, c4, d4, e4 = f(P + hs * c3, R + hs * d3, L + hs * e3, tau_r, tau_l, slip)
            s = hs / 6.0
            X += s * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
            Y += s * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
            P += s * (c1 + 2.0 * c2 + 2.0 * c3 + c4)
            R += s * (d1 + 2.0 * d2 + 2.0 * d3 + d4)
            L += s * (e1 + 2.0 * e2 + 2.0 * e3 + e4)
        return np.array([X, Y, P, R, L])
