"""Fixed-step co-simulation master for the project's FMUs (FMI 2.0 through fmpy).

The engine knows FMUs only through FMI: it never imports ``fuzzycosim.fmus`` or
``fuzzycosim.controllers`` (the application layer, ``fuzzycosim.app``, brings the
builder and the design recipes together with it). Layers, as in libcosim: what a system
*is* (``structure``, ``ssp``, ``loader``), how it is stepped (``execution``, ``plan``),
what watches or changes a run (``observer``, ``scenario``, ``metrics``, ``plots``), and
the FMI side (``fmu``, ``quirks``).
"""

from .errors import (
    AlgebraicLoopError,
    ConfigurationError,
    FMUError,
    OrchestratorError,
    SystemStructureError,
)
from .execution import Execution, RunResult
from .loader import load_system
from .structure import Component, Connection, SystemStructure

__all__ = [
    "AlgebraicLoopError",
    "Component",
    "ConfigurationError",
    "Connection",
    "Execution",
    "FMUError",
    "OrchestratorError",
    "RunResult",
    "SystemStructure",
    "SystemStructureError",
    "load_system",
]
