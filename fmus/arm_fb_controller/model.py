"""ArmFBController FMU: the FB baseline of seed 001 Example 2 (81 rules on the state).

Same error feedback, gains and update laws as ArmFFBController; the premises are the
measured state (q1, q2, q1', q2') with 3 sets each. The nonlinear damper is off, as in
the paper's FB design (seed 001 Remark 4).
"""

from __future__ import annotations

from fuzzycosim.fmus.common.adaptive_fuzzy_slave import ARM_DEFAULTS, AdaptiveFuzzySlave

__all__ = ["ArmFBControllerSlave"]

SETS = ((-1.0, 0.0, 1.0), 0.5)  # GUESS: q, q' of the reference span [-1, 1]


class ArmFBControllerSlave(AdaptiveFuzzySlave):
    """FB controller: 3 sets on each of q1, q2, q1', q2' (3^4 = 81 product rules)."""

    fmu_name = "ArmFBController"
    fmu_description = (
        "Feedback-based adaptive fuzzy controller (seed 001 baseline) for a two-link arm: "
        "81 rules over (q1, q2, q1', q2'), same error feedback as ArmFFBController"
    )
    default_stop = 20.0
    default_step = 1e-3
    M = 2
    MODE = "fb"
    RULES = "product"
    PREMISES = "default"
    PARTITIONS = (SETS, SETS, SETS, SETS)
    X_UNIT = "rad"
    U_UNIT = "N.m"
    DEFAULTS = {**ARM_DEFAULTS, "psi": 0.0, "rho2": 0.0}
