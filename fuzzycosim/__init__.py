"""fuzzycosim: FMI co-simulation components for adaptive fuzzy control.

Packages
--------
fuzzycosim.controllers
    The control and estimation mathematics (no FMI).
fuzzycosim.fmus
    One folder per FMU, the FMU runtime and the builder.
fuzzycosim.orchestrator
    The co-simulation engine: system structure (SSP), execution, observers, scenarios.
fuzzycosim.systems
    The papers' systems (YAML), their design recipes and tables.
fuzzycosim.app, fuzzycosim.sweep, fuzzycosim.cluster, fuzzycosim.cli
    The application layer (build, design, run a study, sweeps and what they ship to
    cluster workers) and the command line.
"""

from __future__ import annotations

from importlib import metadata as _metadata

try:
    __version__ = _metadata.version("fuzzycosim")
except _metadata.PackageNotFoundError:  # pragma: no cover - running from a bare checkout
    __version__ = "0+unknown"

from fuzzycosim.app import RunResult, Workspace, run  # noqa: E402
from fuzzycosim.orchestrator.errors import (  # noqa: E402
    AlgebraicLoopError,
    ConfigurationError,
    FMUError,
    OrchestratorError,
    SystemStructureError,
)
from fuzzycosim.orchestrator.execution import Execution  # noqa: E402
from fuzzycosim.orchestrator.loader import available_systems, load_system  # noqa: E402
from fuzzycosim.orchestrator.structure import SystemStructure  # noqa: E402

__all__ = [
    "AlgebraicLoopError",
    "ConfigurationError",
    "Execution",
    "FMUError",
    "OrchestratorError",
    "RunResult",
    "SystemStructure",
    "SystemStructureError",
    "Workspace",
    "__version__",
    "available_systems",
    "load_system",
    "run",
]
