"""Cart-pole (inverted pendulum) dynamics of seed 001 Example 1, Wang's benchmark.

State ``x = [x1, x2]`` (pole angle from the upright, rad; angular velocity, rad/s);
input ``u`` (force on the cart, N) and ``d`` (additive angular-acceleration
disturbance, rad/s^2)::

    x1' = x2
    x2' = [g sin x1 - m l x2^2 cos x1 sin x1 / (mc + m) + cos x1 u / (mc + m)]
          / [l (4/3 - m cos^2 x1 / (mc + m))] + d

so that ``x2' = f(x) + g(x) u + d`` with ``g(x) > 0`` for |x1| < pi/2
(seed-models §2.3).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["PendulumParams", "f_and_g", "rhs"]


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
    x1, x2 = float(x[0]), float(x[1])
    c, s = np.cos(x1), np.sin(x1)
    mt = p.mc + p.m
    den = p.l * (4.0 / 3.0 - p.m * c * c / mt)
    f = (p.g * s - p.m * p.l * x2 * x2 * c * s / mt) / den
    gg = (c / mt) / den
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
    f, gg = f_and_g(x, p)
    return np.array([x[1], f + gg * u[0] + u[1]])
