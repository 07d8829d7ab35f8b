"""FBController FMU: the feedback-based (FB) adaptive fuzzy baseline of seed 001.

Same structure and gains as FFBController, but the premises are the measured state
(x, x') and the fuzzy systems approximate f(x), G(x) in the feedback-linearising law.
The nonlinear damper is off by default (psi = rho2 = 0): seed 001 builds its FB
controller "using the similar design except" for the damper (Remark 4).
"""

from __future__ import annotations

import numpy as np

from fuzzycosim.fmus.common.adaptive_fuzzy_slave import AdaptiveFuzzySlave

__all__ = ["FBControllerSlave"]

A = np.pi / 30


class FBControllerSlave(AdaptiveFuzzySlave):
    """FB baseline: fuzzy f_hat(x), G_hat(x) with state premises (5 x 3 = 15 rules)."""

    fmu_name = "FBController"
    fmu_description = (
        "Feedback-based adaptive fuzzy controller (seed 001 baseline), premises x and x' "
        "(5 x 3 = 15 rules), same error feedback as FFBController"
    )
    default_stop = 20.0
    default_step = 1e-3
    M = 1
    MODE = "fb"
    PARTITIONS = (
        (tuple(A * np.array([-1.0, -0.5, 0.0, 0.5, 1.0])), np.pi / 120),
        (tuple(A * np.array([-1.0, 0.0, 1.0])), np.pi / 60),
    )
    X_UNIT = "rad"
    U_UNIT = "N"
    DEFAULTS = {"psi": 0.0, "rho2": 0.0}
