"""FFBController FMU: seed 001's mixed feedforward/feedback adaptive fuzzy controller.

Sized for the inverted pendulum (M = 1): premises xd (5 sets) and xd' (3 sets),
15 product rules.
"""

from __future__ import annotations

import numpy as np

from fuzzycosim.fmus.common.adaptive_fuzzy_slave import AdaptiveFuzzySlave

__all__ = ["FFBControllerSlave"]

A = np.pi / 30  # amplitude of the pendulum reference (seed-models §2.3)


class FFBControllerSlave(AdaptiveFuzzySlave):
    """FFB controller: feedforward fuzzy compensator on (xd, xd'), H-infinity term, damper."""

    fmu_name = "FFBController"
    fmu_description = (
        "Mixed feedforward/feedback adaptive fuzzy controller (seed 001), premises xd and "
        "xd' (5 x 3 = 15 rules), H-infinity gain, nonlinear damper, projected update laws"
    )
    default_stop = 20.0
    default_step = 1e-3
    M = 1
    MODE = "ffb"
    PARTITIONS = (
        (tuple(A * np.array([-1.0, -0.5, 0.0, 0.5, 1.0])), np.pi / 120),
        (tuple(A * np.array([-1.0, 0.0, 1.0])), np.pi / 60),
    )
    X_UNIT = "rad"
    U_UNIT = "N"
