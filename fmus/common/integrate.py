"""Fixed-step integrators used inside ``do_step``.

The plants integrate their ODEs with the classical fourth-order Runge-Kutta method on a
fixed number of substeps per communication step, inputs held constant over the step.
A fixed-step scheme is written here by hand (instead of ``scipy.integrate.solve_ivp``)
for two reasons: the co-simulated trajectory must equal the monolithic reference bit for
bit at the same step, which an adaptive error controller does not guarantee, and the
per-call overhead of ``solve_ivp`` (about 100 microseconds) would dominate a 1 ms step
of a two-state ODE.

:func:`rk4_stage` and :func:`rk4_update` are the same scheme as compiled kernels (see
:mod:`controllers.jit`) for the plants' compiled integrators: a plant's kernel evaluates
its right-hand side and combines the stages with them, so the weights live here once.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from fuzzycosim.controllers.jit import kernel

__all__ = ["rk4_step", "rk4_integrate", "rk4_stage", "rk4_update"]

Dynamics = Callable[[float, np.ndarray, np.ndarray], np.ndarray]


def rk4_step(f: Dynamics, t: float, x: np.ndarray, u: np.ndarray, h: float) -> np.ndarray:
    """One classical Runge-Kutta step of ``x' = f(t, x, u)`` with ``u`` held.

    Parameters
    ----------
    f : callable
        Right-hand side ``f(t, x, u) -> ndarray(n,)``.
    t : float
        Time at the start of the step, s.
    x : ndarray, shape (n,)
        State at ``t``.
    u : ndarray, shape (p,)
        Input, held constant over the step.
    h : float
        Step size, s.

    Returns
    -------
    ndarray, shape (n,)
        State at ``t + h``.
    """
    k1 = f(t, x, u)
    k2 = f(t + 0.5 * h, x + 0.5 * h * k1, u)
    k3 = f(t + 0.5 * h, x + 0.5 * h * k2, u)
    k4 = f(t + h, x + h * k3, u)
    return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def rk4_integrate(
    f: Dynamics, t: float, x: np.ndarray, u: np.ndarray, h: float, n_sub: int
) -> np.ndarray:
    """Integrate over ``[t, t + h]`` with ``n_sub`` equal RK4 substeps, ``u`` held.

    Parameters
    ----------
    f : callable
        Right-hand side ``f(t, x, u) -> ndarray(n,)``.
    t, h : float
        Start time and length of the communication step, s.
    x : ndarray, shape (n,)
        State at ``t``.
    u : ndarray, shape (p,)
        Held input.
    n_sub : int
        Number of substeps (>= 1).

    Returns
    -------
    ndarray, shape (n,)
        State at ``t + h``.
    """
    hs = h / n_sub
    for j in range(n_sub):
        x = rk4_step(f, t + j * hs, x, u, hs)
    return x


@kernel
def rk4_stage(x: np.ndarray, k: np.ndarray, a: float, out: np.ndarray) -> None:
    """Stage argument ``out = x + a k`` (``a = h/2`` or ``h``), shape (n,); ``out`` may be ``x``."""
    for i in range(x.shape[0]):
        out[i] = x[i] + a * k[i]


@kernel
def rk4_update(x: np.ndarray, k1: np.ndarray, k2: np.ndarray, k3: np.ndarray, k4: np.ndarray,
               h: float, out: np.ndarray) -> None:
    """RK4 combination ``out = x + (h/6)(k1 + 2 k2 + 2 k3 + k4)``, shape (n,); ``out`` may be ``x``.

    The same arithmetic, operation by operation, as :func:`rk4_step`.
    """
    c = h / 6.0
    for i in range(x.shape[0]):
        out[i] = x[i] + c * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
