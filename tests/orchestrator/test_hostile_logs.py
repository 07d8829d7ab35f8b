"""An FMU that logs a long line at every step (the Crasher test FMU, ``tests/fmus/crasher``,
with ``chatter``), end to end through the runtime and the master: its instance keeps the
last :data:`~fuzzycosim.orchestrator.fmu.MAX_LOG_LINES` lines, FMI 2.0 and FMI 3.0."""

from __future__ import annotations

import resource
import shutil
from pathlib import Path

import pytest

from benchmarks.hostile_files import CRASH_YAML, build_crasher
from fuzzycosim.orchestrator.execution import Execution
from fuzzycosim.orchestrator.fmu import MAX_LOG_LINES
from fuzzycosim.orchestrator.loader import load_system

STEPS = 5000  # 5 s at 1 ms: 2.5 times the lines an instance may hold before it trims


@pytest.mark.parametrize("fmi", ["2.0", "3.0"])
def test_chatty_fmu_keeps_the_last_log_lines(fmi: str, fmu_dir: Path, tmp_path: Path) -> None:
    fmu = build_crasher(fmu_dir.parent / "test-fmus" / fmi, fmi_version=fmi)
    shutil.copy(fmu, tmp_path / "Crasher.fmu")
    (tmp_path / "crash.yaml").write_text(CRASH_YAML.format(mode=0, chatter=2000).replace("stop_time: 0.05",
                                                                                         "stop_time: 5.0"))
    ex = Execution(load_system(tmp_path / "crash.yaml"), fmu_dir)  # the FMI version: the FMU's own
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    try:
        ex.run()
        (inst,) = ex.instances()
        log = list(inst.log)
    finally:
        ex.close()
    steps = [line for line in log if "] step " in line]
    assert MAX_LOG_LINES - 1 <= len(log) <= 2 * MAX_LOG_LINES
    assert log[0].startswith("[...] ") and "earlier log lines dropped" in log[0]
    assert f"step {STEPS} at t = 4.999 " in steps[-1] and len(steps[-1]) > 2000
    # 5000 lines of 2 KB would be 10 MB; kept: at most 2000 of them (4 MB), the growth well below
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss0 < 60_000  # kB
