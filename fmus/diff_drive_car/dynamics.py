"""Non-holonomic differential-drive car (seed 002 (8)-(9), LABMATE parameters).

State ``[x, y, phi, wr, wl]``: pose and wheel speeds ``eta = [wr, wl]`` (rad/s).
Kinematics (8): ``x' = c b (wr + wl) cos phi``, ``y' = c b (wr + wl) sin phi + slip``,
``phi' = c (wr - wl)`` with ``c = r / (2 b)``; ``slip`` is a lateral disturbance
velocity along the world y axis (the paper's y steps).
Dynamics (9): ``Mbar eta' + Vbar eta = tau`` with
``Mbar = [[b^2 c^2 m + c^2 I + Iw, b^2 c^2 m - c^2 I], [b^2 c^2 m - c^2 I, b^2 c^2 m + c^2 I + Iw]]``,
``Vbar = 2 b c^3 d mc (wr - wl) [[0, 1], [-1, 0]]``, ``m = mc + 2 mw``,
``I = mc d^2 + Ic + 2 mw b^2 + 2 Im``.

The equations are the compiled kernels :func:`car_rhs` ((8)-(9) with ``Mbar^-1`` and
``Vbar`` through the packed constants of :func:`packed`) and :func:`car_integrate` (RK4
substeps, inputs held; see :mod:`controllers.jit`); :func:`rhs` and
:class:`CarIntegrator` call them. :func:`mass_matrix` and :func:`coriolis` give the
matrices of (9) themselves.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fuzzycosim.controllers.jit import kernel
from fuzzycosim.fmus.common.integrate import rk4_stage, rk4_update

__all__ = ["CarIntegrator", "CarParams", "car_integrate", "car_rhs", "coriolis", "mass_matrix", "p_vector",
           "packed", "rhs"]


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
    """``Mbar`` (2, 2) of (9)."""
    p = p_vector(a)
    return np.array([[p[0], p[1]], [p[1], p[0]]])


def coriolis(eta: np.ndarray, a: CarParams) -> np.ndarray:
    """``Vbar(eta)`` (2, 2) of (9)."""
    return p_vector(a)[2] * (eta[0] - eta[1]) * np.array([[0.0, 1.0], [-1.0, 0.0]])


def packed(a: CarParams) -> np.ndarray:
    """Constants of the kernels, shape (5,): ``[i11, i12, p3, c b, c]``.

    ``Mbar^-1 = [[i11, i12], [i12, i11]]`` (``i11 = p1 / det``, ``i12 = -p2 / det``,
    ``det = p1^2 - p2^2``) and ``Vbar eta = p3 (wr - wl) [wl, -wr]``.

    Raises
    ------
    ValueError
        ``Mbar`` is not positive definite.
    """
    p1, p2, p3 = (float(v) for v in p_vector(a))
    det = p1 * p1 - p2 * p2
    if not det > 0:
        raise ValueError(f"mass matrix not positive definite (p1 = {p1}, p2 = {p2})")
    return np.array([p1 / det, -p2 / det, p3, a.c * a.b, a.c])


@kernel
def car_rhs(x: np.ndarray, tau_r: float, tau_l: float, slip: float, K: np.ndarray, out: np.ndarray) -> None:
    """Right-hand side of (8)-(9) into ``out``.

    Parameters
    ----------
    x : ndarray, shape (5,)
        ``[x, y, phi, wr, wl]``.
    tau_r, tau_l : float
        Wheel torques, N m.
    slip : float
        Lateral slip velocity along world y, m/s.
    K : ndarray, shape (5,)
        :func:`packed` constants.
    out : ndarray, shape (5,)
        Output: ``x'`` (may not be ``x``).
    """
    phi, wr, wl = x[2], x[3], x[4]
    v = K[3] * (wr + wl)
    k = K[2] * (wr - wl)  # Vbar eta = k [wl, -wr]
    r1 = tau_r - k * wl
    r2 = tau_l + k * wr
    out[0] = v * math.cos(phi)
    out[1] = v * math.sin(phi) + slip
    out[2] = K[4] * (wr - wl)
    out[3] = K[0] * r1 + K[1] * r2
    out[4] = K[1] * r1 + K[0] * r2


@kernel
def car_integrate(x: np.ndarray, tau_r: float, tau_l: float, slip: float, h: float, n_sub: int, K: np.ndarray,
                  out: np.ndarray) -> None:
    """Integrate (8)-(9) over ``[t, t + h]``: ``n_sub`` equal RK4 substeps, inputs held.

    Parameters
    ----------
    x : ndarray, shape (5,)
        State at ``t`` (not modified).
    tau_r, tau_l, slip : float
        Inputs held over the step (N m, N m, m/s).
    h : float
        Step length, s.
    n_sub : int
        Substeps (>= 1).
    K : ndarray, shape (5,)
        :func:`packed` constants.
    out : ndarray, shape (5,)
        Output: the state at ``t + h`` (may not be ``x``).
    """
    hs = h / n_sub
    xc = out
    for i in range(5):
        xc[i] = x[i]
    k1, k2, k3, k4, xs = np.empty(5), np.empty(5), np.empty(5), np.empty(5), np.empty(5)
    for _ in range(n_sub):
        car_rhs(xc, tau_r, tau_l, slip, K, k1)
        rk4_stage(xc, k1, 0.5 * hs, xs)
        car_rhs(xs, tau_r, tau_l, slip, K, k2)
        rk4_stage(xc, k2, 0.5 * hs, xs)
        car_rhs(xs, tau_r, tau_l, slip, K, k3)
        rk4_stage(xc, k3, hs, xs)
        car_rhs(xs, tau_r, tau_l, slip, K, k4)
        rk4_update(xc, k1, k2, k3, k4, hs, xc)


def rhs(t: float, x: np.ndarray, u: np.ndarray, a: CarParams) -> np.ndarray:
    """``x' = f(t, x, u, params)`` (5,), ``x = [x, y, phi, wr, wl]``, ``u = [tau_r, tau_l, slip]`` (:func:`car_rhs`)."""
    out = np.empty(5)
    car_rhs(np.ascontiguousarray(x, dtype=float), float(u[0]), float(u[1]), float(u[2]), packed(a), out)
    return out


class CarIntegrator:
    """:func:`car_integrate` with the constants of ``Mbar^-1`` and ``Vbar`` computed once.

    Raises
    ------
    ValueError
        ``Mbar`` is not positive definite.
    """

    def __init__(self, a: CarParams) -> None:
        self.K = packed(a)

    def integrate(self, x: np.ndarray, tau_r: float, tau_l: float, slip: float, h: float, n_sub: int) -> np.ndarray:
        """State ``[x, y, phi, wr, wl]`` (5,) after ``h`` s with ``n_sub`` RK4 substeps, inputs held."""
        out = np.empty(5)
        car_integrate(np.ascontiguousarray(x, dtype=float), float(tau_r), float(tau_l), float(slip), float(h),
                      int(n_sub), self.K, out)
        return out
