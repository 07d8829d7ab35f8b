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

from dataclasses import dataclass

import numpy as np

__all__ = ["CarParams", "mass_matrix", "coriolis", "rhs", "p_vector"]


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
