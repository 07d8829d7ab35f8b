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


def third_party_tool(name: str) -> Path:
    """Path of a third-party FMI/SSP host (``fmusim``, ``OMSimulator``), or skip.

    Looked up as ``$FUZZYCOSIM_<NAME>`` (upper case) and then on ``PATH``; a test that
    needs the host is skipped with the reason when neither has it.
    """
    import os
    import shutil

    env = os.environ.get(f"FUZZYCOSIM_{name.upper()}")
    found = env if env and Path(env).is_file() else shutil.which(name)
    if not found:
        pytest.skip(f"{name} not found (set FUZZYCOSIM_{name.upper()} or put it on PATH)")
    return Path(found)


@pytest.fixture(scope="session")
def fmusim() -> Path:
    """The FMI project's reference simulator ``fmusim``, or skip."""
    return third_party_tool("fmusim")


@pytest.fixture(scope="session")
def omsimulator() -> Path:
    """OpenModelica's ``OMSimulator`` command line, or skip."""
    return third_party_tool("OMSimulator")
