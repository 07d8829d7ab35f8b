"""Control mathematics of fuzzycosim: fuzzy inference, projections, LMI gains, controllers.

Plain functions and small classes with no FMI dependency; FMUs vendor this package
(possibly under another name), so all internal imports are relative.

Modules
-------
errors
    :class:`ControllerError`, :class:`DesignError`, :class:`ParameterError`.
fuzzy
    Gaussian partitions, product/diagonal rule bases, fuzzy basis functions, ``Y_d``.
projection
    Smooth projection (seed 000 update law (10)), ball clipping, eigenvalue projection.
lmi
    H-infinity gain LMI (structure of seed 000 (15) / seed 001 (27), reconstructed).
adaptive_fuzzy
    FFB adaptive fuzzy controller of seed 001 and its FB baseline.
ts_ffa
    TS feed-forward fuzzy approximator controllers of seed 000, Theorems 1-3.
"""

from .adaptive_fuzzy import AdaptiveFuzzyConfig, AdaptiveFuzzyController, ControlOutput
from .errors import ControllerError, DesignError, ParameterError
from .fuzzy import (
    DiagonalRuleBase,
    GaussianPartition,
    ProductRuleBase,
    RuleBase,
    block_regressor,
    gaussian_membership,
    rule_table,
)
from .lmi import (
    HinfDesign,
    MotionForceDesign,
    design_hinf_gain,
    design_motion_force_gains,
    estimate_mismatch_bound,
    lmi39_matrix,
    lmi_matrix,
    sample_mismatch_jacobians,
)
from .motion_force import (
    MotionForceConfig,
    MotionForceController,
    MotionForceOutput,
    chi_vector,
    constraint_jacobians,
    premise_basis,
    torque_distribution,
)
from .projection import (
    clip_to_ball,
    project_min_eigenvalue,
    projected_euler_step,
    smooth_projection,
)
from .ts_ffa import TSFFAConfig, TSFFAController, TSFFAOutput, chi_bar

__all__ = [
    "AdaptiveFuzzyConfig",
    "AdaptiveFuzzyController",
    "ControlOutput",
    "ControllerError",
    "DesignError",
    "DiagonalRuleBase",
    "GaussianPartition",
    "HinfDesign",
    "ParameterError",
    "ProductRuleBase",
    "RuleBase",
    "block_regressor",
    "clip_to_ball",
    "design_hinf_gain",
    "estimate_mismatch_bound",
    "gaussian_membership",
    "lmi_matrix",
    "project_min_eigenvalue",
    "projected_euler_step",
    "rule_table",
    "sample_mismatch_jacobians",
    "smooth_projection",
    "TSFFAConfig",
    "TSFFAController",
    "TSFFAOutput",
    "chi_bar",
    "MotionForceDesign",
    "design_motion_force_gains",
    "lmi39_matrix",
    "MotionForceConfig",
    "MotionForceController",
    "MotionForceOutput",
    "chi_vector",
    "constraint_jacobians",
    "premise_basis",
    "torque_distribution",
]
