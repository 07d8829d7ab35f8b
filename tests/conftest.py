"""Shared fixtures: the FMUs are built once per session (incrementally) into build/fmus."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))


@pytest.fixture(scope="session")
def fmu_dir() -> Path:
    """Folder with every built FMU (``<Name>.fmu``)."""
    from fuzzycosim.fmus.builder import build_all

    out = ROOT / "build" / "fmus"
    build_all(out)
    return out


@pytest.fixture(scope="session")
def fmu_paths(fmu_dir: Path) -> dict[str, Path]:
    """``{FMU name: path}`` of every built FMU."""
    return {p.stem: p for p in sorted(fmu_dir.glob("*.fmu"))}


@pytest.fixture(scope="session")
def fmu3_dir() -> Path:
    """Folder with every FMI 3.0 build (``build/fmus/3.0/<Name>.fmu``)."""
    from fuzzycosim.fmus.builder import FMI3_SUBDIR, build_all

    out = ROOT / "build" / "fmus" / FMI3_SUBDIR
    build_all(out, fmi_version="3.0")
    return out
