"""Fixed-step co-simulation master for the project's FMUs (FMI 2.0 through fmpy).

The orchestrator knows FMUs only through FMI: it never imports ``fmus`` or
``controllers`` (the command-line front door dispatches ``build`` and ``design`` to
them, see ``orchestrator.cli``).
"""

from .errors import (
    AlgebraicLoopError,
    ConfigurationError,
    FMUError,
    OrchestratorError,
    SystemStructureError,
)
from .execution import Execution, RunResult
from .structure import Component, Connection, SystemStructure, load_system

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
