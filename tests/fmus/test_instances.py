"""Instances: independence, fmi2Reset, every FMU in one process, and the same in libcosim."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from fuzzycosim.orchestrator.fmu import FmuInstance, load_image

NAMES = ["InvertedPendulum", "ReferenceGenerator", "FFBController", "FBController",
         "TwoLinkArm", "ArmFFBController", "ArmFBController", "TSFFAController",
         "CooperativeRobots", "ObjectReference", "MotionForceController",
         "DiffDriveCar", "CarSensors", "CarEKF", "CarKinematicController", "CarTorqueController",
         "UnicycleReference"]
N, H = 100, 1e-3
_count = [0]


def _start(path: Path, scale: float) -> tuple[FmuInstance, object, object]:
    _count[0] += 1
    inst = FmuInstance(f"inst{_count[0]}", load_image(path))
    inst.instantiate()
    inst.setup_experiment(0.0, None)
    inst.enter_initialization_mode()
    md = inst.image.md
    if md.modelName == "ReferenceGenerator":
        inst.set_start("amplitude[1]", scale, "test")
    if md.modelName == "ObjectReference":
        inst.set_start("radius", 0.1 * scale, "test")
    if md.modelName == "UnicycleReference":
        inst.set_start("ur", scale, "test")
    inst.exit_initialization_mode()
    ins = [v.name for v in md.modelVariables if v.causality == "input" and v.type == "Real"]
    outs = [v.name for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    return inst, inst.make_real_port(ins, "test") if ins else None, inst.make_real_port(outs, "test")


def _drive(inp: object, k: int, scale: float) -> None:
    if inp is not None:
        inp.write([scale * 0.01 * math.sin(0.01 * k + j) for j in range(inp.n)])


def _solo(path: Path, scale: float) -> np.ndarray:
    inst, inp, out = _start(path, scale)
    rows = []
    for k in range(N):
        _drive(inp, k, scale)
        inst.do_step(k * H, H)
        rows.append(out.read().copy())
    inst.terminate()
    inst.free()
    return np.array(rows)


@pytest.mark.parametrize("name", NAMES)
def test_two_instances_are_independent(fmu_paths: dict[str, Path], name: str) -> None:
    """Two instances stepped interleaved equal each one run alone (bit for bit)."""
    ref_a, ref_b = _solo(fmu_paths[name], 1.0), _solo(fmu_paths[name], 2.0)
    a, b = _start(fmu_paths[name], 1.0), _start(fmu_paths[name], 2.0)
    rows_a, rows_b = [], []
    for k in range(N):
        for (inst, inp, out), scale, rows in ((a, 1.0, rows_a), (b, 2.0, rows_b)):
            _drive(inp, k, scale)
            inst.do_step(k * H, H)
            rows.append(out.read().copy())
    np.testing.assert_array_equal(np.array(rows_a), ref_a)
    np.testing.assert_array_equal(np.array(rows_b), ref_b)
    assert not np.array_equal(ref_a, ref_b)
    for inst, _, _ in (a, b):
        inst.terminate()
        inst.free()


@pytest.mark.parametrize("name", NAMES)
def test_reset_then_rerun_reproduces(fmu_paths: dict[str, Path], name: str) -> None:
    """fmi2Reset returns to the instantiated state: a second run repeats the first."""
    inst, inp, out = _start(fmu_paths[name], 1.0)
    runs = []
    for attempt in range(2):
        rows = []
        for k in range(N):
            _drive(inp, k, 1.0)
            inst.do_step(k * H, H)
            rows.append(out.read().copy())
        runs.append(np.array(rows))
        if attempt == 0:
            inst.reset()
            inst.setup_experiment(0.0, None)
            inst.enter_initialization_mode()
            if inst.image.md.modelName == "ReferenceGenerator":
                inst.set_start("amplitude[1]", 1.0, "test")
            if inst.image.md.modelName == "ObjectReference":
                inst.set_start("radius", 0.1, "test")
            if inst.image.md.modelName == "UnicycleReference":
                inst.set_start("ur", 1.0, "test")
            inst.exit_initialization_mode()
    np.testing.assert_array_equal(runs[0], runs[1])
    inst.terminate()
    inst.free()


def test_every_fmu_in_one_process(fmu_paths: dict[str, Path]) -> None:
    """One instance of each of the FMUs alive at once, stepped in turn: no module
    collisions (each carries its own copy of the project's code) and each equals its
    solo run."""
    refs = {n: _solo(fmu_paths[n], 1.0) for n in NAMES}
    live = {n: _start(fmu_paths[n], 1.0) for n in NAMES}
    rows: dict[str, list] = {n: [] for n in NAMES}
    for k in range(N):
        for n, (inst, inp, out) in live.items():
            _drive(inp, k, 1.0)
            inst.do_step(k * H, H)
            rows[n].append(out.read().copy())
    for n in NAMES:
        np.testing.assert_array_equal(np.array(rows[n]), refs[n])
    import sys

    vendored = {m.split(".")[0] for m in sys.modules if m.startswith("fcs_")}
    assert len(vendored) >= len(NAMES)  # one private package per FMU
    for inst, _, _ in live.values():
        inst.terminate()
        inst.free()


@pytest.mark.slow
def test_every_fmu_together_under_libcosim(fmu_paths: dict[str, Path], tmp_path: Path, fmu_dir: Path) -> None:
    """All FMUs (two instances of the pendulum) in one libcosim execution, as in ours."""
    from benchmarks.libcosim_run import run_libcosim
    from fuzzycosim.orchestrator.binding import bind
    from fuzzycosim.orchestrator.execution import Execution
    from fuzzycosim.orchestrator.observer import Recorder
    from fuzzycosim.orchestrator.ssp import write_ssp
    from fuzzycosim.orchestrator.structure import Component, Study, SystemStructure

    comps = {f"c_{n}": Component(f"c_{n}", n) for n in NAMES}
    comps["c_second_pendulum"] = Component("c_second_pendulum", "InvertedPendulum", {"angle0": 0.02})
    system = SystemStructure(name="all-fmus", description="every FMU, unconnected", components=comps,
                             connections=[], stop_time=0.1, step_size=1e-3, study=Study(algorithm="jacobi"))
    ssp = write_ssp(bind(system, fmu_dir), tmp_path / "all.ssp").path
    signals = ["c_InvertedPendulum.angle", "c_second_pendulum.angle", "c_ReferenceGenerator.y[1]",
               "c_FFBController.u[1]", "c_TwoLinkArm.q_true[1]", "c_ArmFFBController.u[1]",
               "c_ArmFBController.u[2]", "c_TSFFAController.u[1]"]
    lc = run_libcosim(ssp, 0.1, signals)
    ex = Execution(system, fmu_dir, algorithm="jacobi")
    rec = Recorder(signals)
    ex.add_observer(rec)
    ex.run()
    for sig in signals:
        np.testing.assert_allclose(rec.series(sig)[1:], lc[sig], rtol=0, atol=1e-12, err_msg=sig)
    assert not np.allclose(lc["c_InvertedPendulum.angle"], lc["c_second_pendulum.angle"])
