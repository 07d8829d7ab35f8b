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
from .structure import SystemStructure, did_you_mean, load_yaml_system, systems_dir

__all__ = ["BUNDLED_KINDS", "available_systems", "bundled_files", "did_you_mean", "load_system", "resolve_bundled",
           "systems_dir"]

#: the kinds of bundled files and their folder under :func:`systems_dir`
BUNDLED_KINDS = {"system": ".", "base": "bases", "scenario": "scenarios", "sweep": "sweeps"}


def available_systems() -> list[str]:
    """Names of the bundled systems."""
    return sorted(p.stem for p in systems_dir().glob("*.yaml"))


def bundled_files(kind: str) -> dict[str, Path]:
    """The bundled files of one kind (``system``, ``base``, ``scenario``, ``sweep``), by name."""
    return {p.stem: p for p in sorted((systems_dir() / BUNDLED_KINDS[kind]).glob("*.yaml"))}


def resolve_bundled(name_or_path: str | Path, kind: str) -> Path:
    """A file given by path, or else a bundled file of ``kind`` given by name (any current folder).

    ``--scenario pendulum-step-disturbance`` and ``sweep --spec arm-robustness`` name files
    shipped in the package; a path that exists is taken as it is.

    Raises
    ------
    SystemStructureError
        Neither a file nor a bundled name (the message lists the bundled ones).
    """
    p = Path(name_or_path)
    if p.exists():
        return p
    files = bundled_files(kind)
    stem = p.stem if p.suffix in (".yaml", ".yml") else p.name
    if stem in files and (p.parent == Path(".") or p.parent.name == BUNDLED_KINDS[kind]):
        return files[stem]
    if p.suffix in (".yaml", ".yml", ".json") or p.parent != Path("."):
        raise SystemStructureError(f"{kind} file {p} does not exist; bundled {kind}s: {', '.join(files)}")
    raise SystemStructureError(f"unknown {kind} {str(name_or_path)!r}{did_you_mean(str(name_or_path), list(files))}; "
                               f"bundled: {', '.join(files)} (or give a file)")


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
            names = available_systems()
            raise SystemStructureError(
                f"unknown system {str(name_or_path)!r}{did_you_mean(str(name_or_path), names)}; "
                f"available: {', '.join(names)}"
            )
    if not path.exists():
        raise SystemStructureError(f"system file {path} does not exist")
    return load_yaml_system(path)
