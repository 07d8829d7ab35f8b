"""The run folder alone: one run at a time, the previous run's files removed, atomic records."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from fuzzycosim.orchestrator.errors import OrchestratorError
from fuzzycosim.runfolder import FolderInUseError, RunFolder, write_json_atomic


def test_second_holder_is_refused_until_released(tmp_path: Path) -> None:
    first = RunFolder(tmp_path / "run")
    with pytest.raises(FolderInUseError, match=r"in use by another run \(process \d+\)"):
        RunFolder(tmp_path / "run")
    first.release()
    with RunFolder(tmp_path / "run"):
        pass


def test_previous_results_and_figures_are_removed(tmp_path: Path) -> None:
    d = tmp_path / "run"
    d.mkdir()
    (d / "run.json").write_text(json.dumps({"status": "ok", "plots": ["fig.png", "../outside.png"]}))
    (d / "results.csv").write_text("time\n0\n")
    (d / "fig.png").write_bytes(b"png")
    (tmp_path / "outside.png").write_bytes(b"keep")
    (d / "notes.txt").write_text("mine")
    with RunFolder(d) as f:
        f.clear_previous()
    assert sorted(p.name for p in d.iterdir()) == [".lock", "notes.txt"]
    assert (tmp_path / "outside.png").exists()  # a record read back is not trusted with paths


def test_output_folder_that_is_a_file(tmp_path: Path) -> None:
    (tmp_path / "f").write_text("x")
    with pytest.raises(OrchestratorError, match="exists and is not a folder|a part of the path is a file"):
        RunFolder(tmp_path / "f")


def test_atomic_write_leaves_no_temporary_file(tmp_path: Path) -> None:
    write_json_atomic(tmp_path / "run.json", {"status": "running"})
    write_json_atomic(tmp_path / "run.json", {"status": "ok"})
    assert json.loads((tmp_path / "run.json").read_text()) == {"status": "ok"}
    assert [p.name for p in tmp_path.iterdir()] == ["run.json"]
