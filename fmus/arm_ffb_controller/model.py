"""ArmFFBController FMU: seed 001's FFB controller for the two-link arm (Example 2).

M = 2; the paper's three rules over (qd1, qd2): "Rule i: qd1 is X_i and qd2 is X_i".
"""

from __future__ import annotations

from fuzzycosim.fmus.common.adaptive_fuzzy_slave import ARM_DEFAULTS, AdaptiveFuzzySlave

__all__ = ["ArmFFBControllerSlave"]

SETS = ((-1.0, 0.0, 1.0), 0.5)  # GUESS: qd = [sin t, cos t] spans [-1, 1]


class ArmFFBControllerSlave(AdaptiveFuzzySlave):
    """FFB controller, 3 diagonal rules on the desired joint angles."""

    fmu_name = "ArmFFBController"
    fmu_description = (
        "Mixed feedforward/feedback adaptive fuzzy controller (seed 001) for a two-link arm: "
        "3 rules over (qd1, qd2), H-infinity gain, nonlinear damper, projected update laws"
    )
    default_stop = 20.0
    default_step = 1e-3
    M = 2
    MODE = "ffb"
    RULES = "diagonal"
    PREMISES = "position"
    PARTITIONS = (SETS, SETS)
    X_UNIT = "rad"
    U_UNIT = "N.m"
    DEFAULTS = ARM_DEFAULTS
