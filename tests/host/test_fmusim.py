"""Every FMU alone in third-party hosts at its default experiment: the FMI project's
``fmusim`` (FMI 2.0 and 3.0, empty environment) and fmpy's ``simulate_fmu``.

Both hosts try a discarded FMI 2.0 step again as long as ``fmi2GetBooleanStatus
(fmi2Terminated)`` is false. The pendulum leaves its region at t = 1.019 s and the
cooperative robots reach a singular configuration at t = 0.499 s when run alone: the
runtime refuses the repeated step, reports ``fmi2Terminated`` and the run ends there,
with the reason in the log, instead of retrying forever.
"""

from __future__ import annotations

import csv
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from tests.host.test_c_host import FMU_NAMES

#: FMUs whose state leaves its validity region at the default experiment: (time, reason)
ENDS_EARLY = {"InvertedPendulum": (1.019, "pendulum left its region"),
              "CooperativeRobots": (0.499, "singular configuration")}
#: far more than a run takes here (3-8 s), far less than a host retrying forever
TIMEOUT = 240


def _fmusim(fmusim: Path, fmu: Path, out: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(fmusim), "--interface-type", "cs", "--output-file", str(out), str(fmu)],
                          capture_output=True, text=True, timeout=TIMEOUT, env={}, check=False)


def _last_time(path: Path) -> float:
    with path.open(newline="") as fh:
        rows = list(csv.reader(fh))
    return float(rows[-1][0])


@pytest.mark.parametrize("name", FMU_NAMES)
def test_fmi2_fmu_alone_in_fmusim_ends(fmusim: Path, fmu_paths: dict[str, Path], name: str,
                                       tmp_path: Path) -> None:
    """The run ends (exit 0); a state that leaves its region ends it at that time with
    the cause and the end in the log, after one retry (three lines, not millions)."""
    out = tmp_path / "out.csv"
    proc = _fmusim(fmusim, fmu_paths[name], out)
    log = proc.stdout + proc.stderr
    assert proc.returncode == 0, log[-3000:]
    if name in ENDS_EARLY:
        t_end, reason = ENDS_EARLY[name]
        assert _last_time(out) == pytest.approx(t_end, abs=1e-9)
        lines = log.strip().splitlines()
        assert len(lines) == 3, lines
        assert reason in lines[0] and lines[0] == lines[1]
        assert "refused again from the same state with the same inputs" in lines[2]
        assert "fmi2Terminated = fmi2True" in lines[2]
    else:
        assert log.strip() == ""
        assert _last_time(out) > 9.99


@pytest.mark.parametrize("name", FMU_NAMES)
def test_fmi3_fmu_alone_in_fmusim_ends(fmusim: Path, fmu3_dir: Path, name: str, tmp_path: Path) -> None:
    """FMI 3.0: fmusim ends at the first discard (its exit status says so), with the cause."""
    out = tmp_path / "out.csv"
    proc = _fmusim(fmusim, fmu3_dir / f"{name}.fmu", out)
    log = proc.stdout + proc.stderr
    if name in ENDS_EARLY:
        t_end, reason = ENDS_EARLY[name]
        assert proc.returncode != 0 and reason in log, log[-3000:]
        assert _last_time(out) == pytest.approx(t_end, abs=1e-9)
    else:
        assert proc.returncode == 0 and log.strip() == "", log[-3000:]
        assert _last_time(out) > 9.99


@pytest.mark.parametrize("name", sorted(ENDS_EARLY))
def test_fmpy_simulate_fmu_ends_where_the_state_leaves_its_region(fmu_paths: dict[str, Path], name: str) -> None:
    """fmpy's simulate_fmu (FMI 2.0 co-simulation, default experiment) ends at the refused
    step instead of retrying it forever; run in a child process so that a hang is a failure."""
    script = textwrap.dedent(f"""
        import fmpy
        messages = []
        def logger(component, instanceName, status, category, message):
            messages.append(message.decode())
        r = fmpy.simulate_fmu({str(fmu_paths[name])!r}, fmi_type="CoSimulation", logger=logger)
        print(repr(float(r["time"][-1])))
        print(sum("refused again" in m for m in messages))
    """)
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=TIMEOUT,
                          check=False)
    assert proc.returncode == 0, proc.stderr[-3000:]
    last, ended = proc.stdout.split()
    t_end = ENDS_EARLY[name][0]  # fmpy steps by its output interval: the refused step starts before
    assert t_end - 0.05 < float(last) <= t_end + 1e-9
    assert ended == "1"
