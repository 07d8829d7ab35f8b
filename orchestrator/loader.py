"""Load a system from whatever names it: a bundled system's name, YAML, ``.ssd`` or ``.ssp``.

The one entry point for every caller (``run``, ``plan``, sweeps, export, the Python
API): relative ``fmu:`` paths of a file resolve from that file's folder
(:meth:`SystemStructure.resolve_fmu`), whatever the current folder.
"""

from __future__ import annotations

from pathlib import Path

from . import scratch
from .errors import SystemStructureError
from .safeio import check_regular
from .ssp import read_ssd, read_ssp
from .structure import SystemStructure, load_yaml_system

__all__ = ["available_systems", "load_system", "systems_dir"]


def systems_dir() -> Path:
    """The folder holding the bundled systems (``fuzzycosim/systems``)."""
    return Path(__file__).resolve().parent.parent / "systems"


def available_systems() -> list[str]:
    """Names of the bundled systems."""
    return sorted(p.stem for p in systems_dir().glob("*.yaml"))


def load_system(name_or_path: str | Path) -> SystemStructure:
    """Load a system by bundled name (``pendulum-ffb``), a YAML file, an ``.ssd`` or an ``.ssp``.

    Raises
    ------
    SystemStructureError
        Unknown name, unreadable file or invalid content.
    """
    p = Path(name_or_path)
    if p.suffix in (".ssp", ".ssd"):
        check_regular(p, f"system file {p}", SystemStructureError)
        if p.suffix == ".ssd":
            return read_ssd(p)
        work = scratch.make_dir("fcs_ssp_")
        try:
            return read_ssp(p, work)
        except BaseException:
            scratch.remove_dir(work)
            raise
    if p.suffix in (".yaml", ".yml"):
        path = p
    else:
        path = systems_dir() / f"{name_or_path}.yaml"
        if not path.exists():
            raise SystemStructureError(
                f"unknown system {str(name_or_path)!r}; available: {', '.join(available_systems())}"
            )
    if not path.exists():
        raise SystemStructureError(f"system file {path} does not exist")
    return load_yaml_system(path)
