"""The hostile-input harness over every built FMU (benchmarks/hostile.py)."""

from __future__ import annotations

from pathlib import Path

import pytest

from benchmarks.hostile import main

pytestmark = pytest.mark.slow


def test_every_hostile_case_is_refused_cleanly(fmu_dir: Path, capsys: pytest.CaptureFixture) -> None:
    """NaN/inf/1e300 inputs, non-finite and out-of-range parameters, zero/negative/NaN
    steps and out-of-order calls: each case ends in a non-OK status with a log message
    naming the cause; no FMU's child process crashes or hangs."""
    rc = main(["--fmus", str(fmu_dir)])
    out = capsys.readouterr().out
    summary = out.strip().splitlines()[-1]
    tried, passed = int(summary.split()[0]), int(summary.split()[2])
    assert rc == 0, out
    assert tried == passed and tried > 500
    assert "CRASH" not in out and "HANG" not in out
