"""The benchmarks' monolithic limit runs the same models as the co-simulation: the same
trajectories, bit for bit, so ours / monolithic compares like with like."""

from __future__ import annotations

from pathlib import Path

import pytest

from benchmarks.direct import run_direct
from fuzzycosim.app import design_overrides, ensure_design
from fuzzycosim.orchestrator.execution import Execution
from fuzzycosim.orchestrator.loader import load_system

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("name, stop, refs", [
    ("pendulum-ffb", 0.5, ["plant.angle", "controller.u[1]", "controller.theta_f_norm"]),
    ("twolink-ffb", 0.3, ["plant.q[1]", "plant.q[2]", "controller.u[1]", "controller.u[2]"]),
    ("car-fuzzy-ekf", 0.05, ["plant.pose[1]", "plant.pose[2]", "ekf.pose_hat[3]", "torque.tau[1]",
                             "kinematic.gains[2]"]),
])
def test_direct_run_equals_the_cosimulation(name: str, stop: float, refs: list[str], fmu_dir: Path) -> None:
    system = load_system(name)
    ov = design_overrides(ensure_design(system, ROOT / "build")) if system.study.design else {}
    ex = Execution(system, fmu_dir, stop_time=stop, parameter_overrides=ov)
    ex.run()
    _, direct = run_direct(system, fmu_dir, ov, stop)
    for ref in refs:
        assert direct.get(ref) == ex.get(ref), ref
    assert ex.get(refs[0]) != 0.0
