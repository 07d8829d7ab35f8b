"""Sinusoidal command signals and their first two derivatives."""

from __future__ import annotations

import numpy as np

__all__ = ["sinusoid"]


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
    arg = omega * t + phase
    s, c = np.sin(arg), np.cos(arg)
    return offset + amplitude * s, amplitude * omega * c, -amplitude * omega * omega * s
