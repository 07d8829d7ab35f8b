"""Deliverables written without following a planted link: the FMI cross-check folders
(``orchestrator/crosscheck.py``), checked on the Crasher test FMU (``tests/fmus/crasher``)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from benchmarks.hostile_files import build_crasher
from fuzzycosim.orchestrator.crosscheck import crosscheck_dir, write_crosscheck
from fuzzycosim.orchestrator.safeio import UnsafePathError

VICTIM_TEXT = "a file the cross-check must not touch\n"


@pytest.fixture(scope="module")
def crasher_dir(tmp_path_factory: pytest.TempPathFactory, fmu_dir: Path) -> Path:
    """A folder holding only the Crasher FMU (mode 0: it runs to the end)."""
    out = tmp_path_factory.mktemp("crasher-only")
    shutil.copy(build_crasher(fmu_dir.parent / "test-fmus"), out / "Crasher.fmu")
    return out


def _victims(tmp_path: Path) -> tuple[Path, Path]:
    victim, folder = tmp_path / "victim.txt", tmp_path / "victim-dir"
    victim.write_text(VICTIM_TEXT)
    folder.mkdir()
    return victim, folder


def test_crosscheck_replaces_planted_links(crasher_dir: Path, tmp_path: Path) -> None:
    victim, folder = _victims(tmp_path)
    out = tmp_path / "xc"
    base = crosscheck_dir(out)
    base.mkdir(parents=True)
    (base / "report.json").symlink_to(victim)
    (base / "Crasher").symlink_to(folder)  # where the FMU's deliverables go
    reports = write_crosscheck(crasher_dir, out)
    assert victim.read_text() == VICTIM_TEXT
    assert list(folder.iterdir()) == []
    assert [r["fmu"] for r in reports] == ["Crasher"] and not reports[0]["problems"]
    assert not (base / "report.json").is_symlink() and not (base / "Crasher").is_symlink()
    assert (base / "Crasher" / "Crasher_ref.csv").stat().st_size > 0
    assert (base / "Crasher" / "Crasher_in.csv").read_text().startswith("time,x\n")


def test_crosscheck_refuses_a_linked_folder_on_the_way(crasher_dir: Path, tmp_path: Path) -> None:
    _, folder = _victims(tmp_path)
    out = tmp_path / "xc"
    out.mkdir()
    (out / "fmus").symlink_to(folder)
    with pytest.raises(UnsafePathError, match="cross-check folder .*fmus is a symbolic link"):
        write_crosscheck(crasher_dir, out)
    assert list(folder.iterdir()) == []
