"""Every packed ``.ssp`` imports, unmodified, into OpenModelica's OMSimulator and runs there as
in our Jacobi run.

OMSimulator is started as a desktop starts it (``env -i PATH=/usr/bin:/bin``) on the archive
``fuzzycosim build`` writes, with only a stop time on the command line: the step is the
file's (OMSimulator's ``oms:FixedStepMaster``), the parameters the file's. Its fixed-step
master steps every component at the base step and, like our Jacobi algorithm, gives each
component the others' outputs of the previous communication point. It has no place for a
component's own rate (it refuses ``ssd:Annotations`` in a component), so a decimated system
is compared with our Jacobi run of the same file with every decimation 1; what the
decimation changes is checked to be far above the tolerance, so that the comparison means
something. The result file is OMSimulator's MAT v4 (full double precision; its CSV prints
12 digits).
"""

from __future__ import annotations

import math
import subprocess
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import scipy.io

from fuzzycosim.app import pack_systems
from fuzzycosim.orchestrator.execution import Execution
from fuzzycosim.orchestrator.loader import available_systems, load_system
from fuzzycosim.orchestrator.observer import Recorder
from fuzzycosim.orchestrator.ssp import ssp_ident
from fuzzycosim.orchestrator.structure import SystemStructure

#: base steps run in each host: short, and two periods of the slowest decimated component
BASE_STEPS = 40
#: the largest difference, relative to the signal's largest magnitude (at least 1): the car
#: from the paper's pose reaches torques of 3.4e5 N.m within 40 steps
TOLERANCE = 1e-9


def steps_for(system: SystemStructure) -> int:
    period = math.lcm(*(c.decimation for c in system.components.values()))
    return max(BASE_STEPS, 2 * period)


def scaled_differences(theirs: dict[str, np.ndarray], ours: dict[str, np.ndarray]) -> dict[str, float]:
    """``max |theirs - ours| / max(1, max |ours|)`` of every signal."""
    return {s: float(np.max(np.abs(theirs[s] - v)) / max(1.0, float(np.max(np.abs(v))))) for s, v in ours.items()}


@pytest.fixture(scope="module")
def ssps(fmu_dir: Path) -> dict[str, Path]:
    """Every bundled system packed as ``fuzzycosim build`` packs it."""
    return {p.stem: p for p in pack_systems(fmu_dir.parent)}


def read_omsimulator_mat(path: Path) -> dict[str, np.ndarray]:
    """``{variable: values}`` (and ``"time"``) of an OMSimulator MAT v4 result (OpenModelica's
    ``binTrans`` layout: ``name`` and ``dataInfo`` by column; ``data_1`` the constants, one row
    each; ``data_2`` one row per variable over time, row 1 the time)."""
    m = scipy.io.loadmat(str(path))
    rows = [str(r) for r in m["name"]]  # the names by column, one character per row
    names = ["".join(r[j] if j < len(r) else " " for r in rows).rstrip("\x00 ") for j in range(max(map(len, rows)))]
    info = np.asarray(m["dataInfo"])
    data_2 = np.asarray(m["data_2"])
    out = {}
    for j, name in enumerate(names):
        matrix, column = int(info[0, j]), int(info[1, j])
        if matrix == 1:  # a constant: its start value, for every time
            row = np.full(data_2.shape[1], np.asarray(m["data_1"])[abs(column) - 1][0])
        else:
            row = data_2[abs(column) - 1]
        out[name] = np.sign(column) * row
    return out


def run_omsimulator(exe: Path, ssp: Path, stop: float, steps: int, work: Path) -> dict[str, np.ndarray]:
    """Run ``ssp`` unmodified in OMSimulator with an empty environment; its result by variable
    (names without the model and system prefix); an error line fails the test."""
    work.mkdir(parents=True, exist_ok=True)
    cmd = [str(exe), f"--stopTime={stop!r}", f"--intervals={steps}", "--resultFile=result.mat",
           f"--tempDir={work}", str(ssp)]
    proc = subprocess.run(cmd, cwd=work, env={"PATH": "/usr/bin:/bin"}, capture_output=True, text=True,
                          timeout=600)
    log = proc.stdout + proc.stderr
    errors = [line for line in log.splitlines() if line.startswith("error:")]
    assert proc.returncode == 0 and not errors, f"OMSimulator on {ssp.name}:\n{log[-3000:]}"
    assert "0 errors" in log, log[-3000:]
    raw = read_omsimulator_mat(work / "result.mat")
    ident = ssp_ident(load_system(ssp).name)
    prefix = f"{ident}.{ident}."
    return {k[len(prefix):] if k.startswith(prefix) else k: v for k, v in raw.items()}


def at_times(oms: dict[str, np.ndarray], times: np.ndarray, name: str) -> np.ndarray:
    """OMSimulator's value of ``name`` at each of ``times``: the first row of each time, the
    outputs the step ending there gave (it writes a time again after the inputs are updated,
    and the stop time a third time at the end)."""
    t = oms["time"]
    tol = 1e-6 * float(np.min(np.diff(times))) if len(times) > 1 else 1e-12  # both sum their steps
    idx = np.searchsorted(t, times - tol, side="left")
    assert np.all(np.abs(t[idx] - times) <= tol), "OMSimulator did not write every base step"
    return oms[name][idx]


def jacobi_run(system: SystemStructure, fmu_dir: Path, stop: float, signals: list[str]) -> Recorder:
    ex = Execution(system, fmu_dir, stop_time=stop, algorithm="jacobi")
    rec = Recorder(signals)
    ex.add_observer(rec)
    ex.run()
    return rec


def undecimated(system: SystemStructure) -> SystemStructure:
    """The system as a host without component rates runs it: every component at the base step."""
    return replace(system, components={n: replace(c, decimation=1) for n, c in system.components.items()})


def max_differences(oms: dict[str, np.ndarray], rec: Recorder, signals: list[str]) -> dict[str, float]:
    """Scaled differences (:func:`scaled_differences`) at every recorded time."""
    times = rec.time
    return scaled_differences({s: at_times(oms, times, s) for s in signals}, {s: rec.series(s) for s in signals})


def compared_signals(system: SystemStructure) -> list[str]:
    """Every connected output (what the components exchange)."""
    return sorted({c.source for c in system.connections})


def systems_marked() -> list:
    """Every bundled system (each a test case; none is expected to differ)."""
    return sorted(available_systems())


@pytest.mark.slow
@pytest.mark.parametrize("name", systems_marked())
def test_omsimulator_runs_packed_system_as_our_jacobi(name: str, ssps: dict[str, Path], fmu_dir: Path,
                                                      omsimulator: Path, tmp_path: Path) -> None:
    """OMSimulator imports the packed file unmodified and its every connected output equals
    our Jacobi run of the same file to 1e-9 (relative to its largest magnitude, at least 1) at
    every base step (40 steps, or two periods of the slowest decimated component)."""
    ssp = ssps[name]
    system = load_system(ssp)
    signals = compared_signals(system)
    steps = steps_for(system)
    stop = steps * system.step_size
    oms = run_omsimulator(omsimulator, ssp, stop, steps, tmp_path / "oms")
    missing = [s for s in signals if s not in oms]
    assert not missing, f"{name}: OMSimulator recorded none of {missing[:5]}"
    decimated = any(c.decimation != 1 for c in system.components.values())
    ours = jacobi_run(undecimated(system) if decimated else system, fmu_dir, stop, signals)
    assert len(ours.time) == steps + 1  # the start and every base step
    diffs = max_differences(oms, ours, signals)
    worst = max(diffs, key=diffs.get)
    print(f"{name}: OMSimulator vs Jacobi max scaled |diff| {diffs[worst]:.3g} ({worst}, {steps} steps)")
    assert all(math.isfinite(d) for d in diffs.values())
    assert diffs[worst] <= TOLERANCE, f"{name}: {worst} differs from OMSimulator by {diffs[worst]:g}"
    if decimated:  # the comparison tells the decimated run from the other one
        multirate = max_differences(oms, jacobi_run(system, fmu_dir, stop, signals), signals)
        assert max(multirate.values()) > 1e3 * TOLERANCE, f"{name}: decimation changes nothing in {stop} s"


def test_packed_file_names_are_identifiers_and_read_back(ssps: dict[str, Path], tmp_path: Path) -> None:
    """What OMSimulator needs of the names, without OMSimulator: the description's and system's
    names are identifiers, our reader gives back the system's own name and decimations."""
    import zipfile

    from lxml import etree

    from fuzzycosim.orchestrator.ssp import OMS, SSD

    for name in ("pendulum-ffb", "car-fuzzy-ekf-c5"):
        with zipfile.ZipFile(ssps[name]) as zf:
            root = etree.fromstring(zf.read("SystemStructure.ssd"))
        sysel = root.find(f"{{{SSD}}}System")
        assert root.get("name") == sysel.get("name") == name.replace("-", "_")
        master = sysel.find(f"{{{SSD}}}Annotations//{{{OMS}}}FixedStepMaster")
        assert master is not None and float(master.get("stepSize")) == load_system(name).step_size
        assert not root.findall(f".//{{{SSD}}}Component/{{{SSD}}}Annotations")
        back = load_system(ssps[name])
        assert back.name == name
        assert {n: c.decimation for n, c in back.components.items()} == {
            n: c.decimation for n, c in load_system(name).components.items()}


def test_ssp_ident() -> None:
    assert ssp_ident("pendulum-ffb") == "pendulum_ffb"
    assert ssp_ident("2link arm") == "_2link_arm"
    assert ssp_ident("plant") == "plant"
    assert ssp_ident("") == "_"

