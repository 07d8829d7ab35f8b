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
    from fmus.builder import build_all

    out = ROOT / "build" / "fmus"
    build_all(out)
    return out


@pytest.fixture(scope="session")
def fmu_paths(fmu_dir: Path) -> dict[str, Path]:
    """``{FMU name: path}`` of every built FMU."""
    return {p.stem: p for p in sorted(fmu_dir.glob("*.fmu"))}


_EXIT_STATUS: list[int] = []


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    _EXIT_STATUS.append(int(exitstatus))


def pytest_unconfigure(config: pytest.Config) -> None:
    """End the test process without interpreter finalization once FMUs were loaded.

    pythonfmu 0.7's wrapper destroys its static interpreter state twice at process exit
    (a C++ static destructor, then its library destructor; valgrind shows the use after
    free): about one test session in six aborted *after* all tests had passed and the
    summary was printed ("corrupted double-linked list", exit code 134). The same guard
    ends ``fuzzycosim`` (``orchestrator.cli.console_main``).
    """
    from orchestrator.fmu import exit_without_finalization

    if _EXIT_STATUS:
        exit_without_finalization(_EXIT_STATUS[-1])
