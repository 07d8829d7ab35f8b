"""Sinusoidal command signals and their first two derivatives (a compiled kernel)."""

from __future__ import annotations

import math

import numpy as np

from fuzzycosim.controllers.jit import kernel

__all__ = ["sinusoid", "sinusoid_into"]


@kernel
def sinusoid_into(t: float, offset: np.ndarray, amplitude: np.ndarray, omega: np.ndarray, phase: np.ndarray,
                  y: np.ndarray, dy: np.ndarray, ddy: np.ndarray) -> None:
    """:func:`sinusoid` written into ``y, dy, ddy`` (each shape (n,)) in place."""
    for i in range(offset.shape[0]):
        arg = omega[i] * t + phase[i]
        s, c = math.sin(arg), math.cos(arg)
        y[i] = offset[i] + amplitude[i] * s
        dy[i] = amplitude[i] * omega[i] * c
        ddy[i] = -amplitude[i] * omega[i] * omega[i] * s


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
    n = np.shape(offset)[0]
    y, dy, ddy = np.empty(n), np.empty(n), np.empty(n)
    sinusoid_into(float(t), np.ascontiguousarray(offset, dtype=float), np.ascontiguousarray(amplitude, dtype=float),
                  np.ascontiguousarray(omega, dtype=float), np.ascontiguousarray(phase, dtype=float), y, dy, ddy)
    return y, dy, ddy
