"""Cart-pole (inverted pendulum) dynamics of seed 001 Example 1, Wang's benchmark.

State ``x = [x1, x2]`` (pole angle from the upright, rad; angular velocity, rad/s);
input ``u`` (force on the cart, N) and ``d`` (additive angular-acceleration
disturbance, rad/s^2)::

    x1' = x2
    x2' = [g sin x1 - m l x2^2 cos x1 sin x1 / (mc + m) + cos x1 u / (mc + m)]
          / [l (4/3 - m cos^2 x1 / (mc + m))] + d

so that ``x2' = f(x) + g(x) u + d`` with ``g(x) > 0`` for |x1| < pi/2
(seed-models §2.3).

The equations are the compiled kernels :func:`pendulum_f_and_g` and
:func:`pendulum_integrate` (RK4 substeps, inputs held; see :mod:`controllers.jit`);
:func:`f_and_g`, :func:`rhs` and :func:`integrate` call them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fuzzycosim.controllers.jit import kernel
from fuzzycosim.fmus.common.integrate import rk4_stage, rk4_update

__all__ = ["PendulumParams", "f_and_g", "integrate", "pendulum_f_and_g", "pendulum_integrate", "rhs"]


@kernel
def pendulum_f_and_g(x1: float, x2: float, mc: float, m: float, l: float, g: float) -> tuple[float, float]:
    """Drift and input gain, ``x2' = f + g u + d`` (seed 001 Example 1; module docstring).

    Parameters
    ----------
    x1, x2 : float
        Angle (rad) and angular velocity (rad/s).
    mc, m, l, g : float
        Cart mass, pole mass, half length, gravity.

    Returns
    -------
    f, gg : float
        ``f(x)`` (rad/s^2) and ``g(x)`` (rad/s^2 per N).
    """
    c, s = math.cos(x1), math.sin(x1)
    mt = mc + m
    den = l * (4.0 / 3.0 - m * c * c / mt)
    f = (g * s - m * l * x2 * x2 * c * s / mt) / den
    gg = (c / mt) / den
    return f, gg


@kernel
def _pendulum_rhs(x: np.ndarray, force: float, disturbance: float, mc: float, m: float, l: float,
                  g: float, out: np.ndarray) -> None:
    f, gg = pendulum_f_and_g(x[0], x[1], mc, m, l, g)
    out[0] = x[1]
    out[1] = f + gg * force + disturbance


@kernel
def pendulum_integrate(x: np.ndarray, force: float, disturbance: float, h: float, n_sub: int,
                       mc: float, m: float, l: float, g: float, out: np.ndarray) -> None:
    """Integrate the pendulum over ``[t, t + h]``: ``n_sub`` equal RK4 substeps, inputs held.

    Parameters
    ----------
    x : ndarray, shape (2,)
        State at ``t`` (not modified).
    force, disturbance : float
        ``u`` (N) and ``d`` (rad/s^2), held over the step.
    h : float
        Step length, s.
    n_sub : int
        Substeps (>= 1).
    mc, m, l, g : float
        Parameters (see :class:`PendulumParams`).

    out : ndarray, shape (2,)
        Output: the state at ``t + h`` (may not be ``x``).
    """
    hs = h / n_sub
    xc = out
    xc[0] = x[0]
    xc[1] = x[1]
    k1, k2, k3, k4, xs = np.empty(2), np.empty(2), np.empty(2), np.empty(2), np.empty(2)
    for _ in range(n_sub):
        _pendulum_rhs(xc, force, disturbance, mc, m, l, g, k1)
        rk4_stage(xc, k1, 0.5 * hs, xs)
        _pendulum_rhs(xs, force, disturbance, mc, m, l, g, k2)
        rk4_stage(xc, k2, 0.5 * hs, xs)
        _pendulum_rhs(xs, force, disturbance, mc, m, l, g, k3)
        rk4_stage(xc, k3, hs, xs)
        _pendulum_rhs(xs, force, disturbance, mc, m, l, g, k4)
        rk4_update(xc, k1, k2, k3, k4, hs, xc)


@dataclass(frozen=True)
class PendulumParams:
    """Physical parameters (seed 001 Example 1; values of Wang's benchmark).

    Attributes
    ----------
    mc : float
        Cart mass, kg (1.0).
    m : float
        Pole mass, kg (0.1).
    l : float
        Half length of the pole, m (0.5).
    g : float
        Gravity, m/s^2 (9.8).
    """

    mc: float = 1.0
    m: float = 0.1
    l: float = 0.5  # noqa: E741 - the paper's symbol
    g: float = 9.8


def f_and_g(x: np.ndarray, p: PendulumParams) -> tuple[float, float]:
    """Drift ``f(x)`` (rad/s^2) and input gain ``g(x)`` (rad/s^2 per N) of the pendulum.

    Parameters
    ----------
    x : ndarray, shape (2,)
        ``[angle, angular velocity]``.
    p : PendulumParams
        Physical parameters.

    Returns
    -------
    f, g : float
        ``x2' = f + g u``.
    """
    f, gg = pendulum_f_and_g(float(x[0]), float(x[1]), p.mc, p.m, p.l, p.g)
    return float(f), float(gg)


def rhs(t: float, x: np.ndarray, u: np.ndarray, p: PendulumParams) -> np.ndarray:
    """Right-hand side ``f(t, x, u, params)``.

    Parameters
    ----------
    t : float
        Time, s (unused: the plant is autonomous).
    x : ndarray, shape (2,)
        State.
    u : ndarray, shape (2,)
        ``[force (N), disturbance (rad/s^2)]``, held over the step.
    p : PendulumParams
        Parameters.

    Returns
    -------
    ndarray, shape (2,)
        ``x'``.
    """
    out = np.empty(2)
    _pendulum_rhs(np.ascontiguousarray(x, dtype=float), float(u[0]), float(u[1]), p.mc, p.m, p.l, p.g, out)
    return out


def integrate(x: np.ndarray, force: float, disturbance: float, h: float, n_sub: int,
              p: PendulumParams) -> np.ndarray:
    """:func:`pendulum_integrate` with the parameters ``p``: state (2,) at ``t + h``."""
    out = np.empty(2)
    pendulum_integrate(np.ascontiguousarray(x, dtype=float), float(force), float(disturbance),
                       float(h), int(n_sub), p.mc, p.m, p.l, p.g, out)
    return out
