"""Sinusoidal command signals and their first two derivatives (a compiled kernel)."""

from __future__ import annotations

import math

import numpy as np

from fuzzycosim.controllers.jit import kernel

__all__ = ["sinusoid"]


@kernel
def sinusoid(
    t: float,
    offset: np.ndarray,
    amplitude: np.ndarray,
    omega: np.ndarray,
    phase: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``y = offset + amplitude sin(omega t + phase)`` and its derivatives.

    Parameters
    ----------
    t : float
        Time, s.
    offset, amplitude, omega, phase : ndarray, shape (n,)
        Per channel; ``omega`` in rad/s, ``phase`` in rad.

    Returns
    -------
    y, dy, ddy : ndarray, shape (n,)
        Command, first and second time derivative.
    """
    n = offset.shape[0]
    y, dy, ddy = np.empty(n), np.empty(n), np.empty(n)
    for i in range(n):
        arg = omega[i] * t + phase[i]
        s, c = math.sin(arg), math.cos(arg)
        y[i] = offset[i] + amplitude[i] * s
        dy[i] = amplitude[i] * omega[i] * c
        ddy[i] = -amplitude[i] * omega[i] * omega[i] * s
    return y, dy, ddy
