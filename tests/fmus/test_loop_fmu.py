"""`fuzzycosim export`: the whole pendulum-ffb loop as one co-simulation FMU."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy.validation import validate_fmu

from orchestrator.cli import design_overrides, ensure_design, export_loop
from orchestrator.execution import Execution
from orchestrator.fmu import FmuInstance, load_image
from orchestrator.observer import Recorder
from orchestrator.structure import load_system

pytestmark = pytest.mark.slow
ROOT = Path(__file__).resolve().parents[2]
SIGNALS = ["plant.angle", "plant.angular_velocity", "controller.u[1]", "controller.e[1]"]


@pytest.fixture(scope="module")
def loop_fmu(fmu_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("loop")
    return export_loop("pendulum-ffb", fmu_dir.parent, out, ["plant.*", "controller.u[1]", "controller.e[1]"])


def _orchestrated(fmu_dir: Path, stop: float) -> np.ndarray:
    system = load_system("pendulum-ffb")
    ov = design_overrides(ensure_design(system, fmu_dir.parent))
    ex = Execution(system, fmu_dir, stop_time=stop, parameter_overrides=ov)
    r = Recorder(SIGNALS)
    ex.add_observer(r)
    ex.run()
    return r.data


def test_loop_fmu_validates(loop_fmu: Path) -> None:
    assert validate_fmu(str(loop_fmu)) == []
    md = load_image(loop_fmu).md
    assert [v.name for v in md.modelVariables] == SIGNALS
    assert md.coSimulation.canGetAndSetFMUstate is False


def test_loop_fmu_matches_orchestrated_run(loop_fmu: Path, fmu_dir: Path) -> None:
    """Communication step 10 ms = 10 base steps: the samples equal the orchestrated run."""
    inst = FmuInstance("loop_test", load_image(loop_fmu))
    inst.instantiate()
    inst.setup_experiment(0.0, None)
    inst.enter_initialization_mode()
    inst.exit_initialization_mode()
    port = inst.make_real_port(SIGNALS, "test")
    rows = [port.read().copy()]
    for k in range(300):
        inst.do_step(k * 0.01, 0.01)
        rows.append(port.read().copy())
    ref = _orchestrated(fmu_dir, 3.0)[::10, 1:]
    np.testing.assert_array_equal(np.array(rows), ref)
    inst.terminate()
    inst.free()


def test_loop_fmu_in_plain_fmpy(loop_fmu: Path, fmu_dir: Path, tmp_path: Path) -> None:
    """fmpy.simulate_fmu (a fresh host process) runs the loop FMU with the same result."""
    code = ("import sys, numpy as np\nfrom fmpy import simulate_fmu\n"
            "r = simulate_fmu(sys.argv[1], stop_time=1.0, step_size=0.01, output_interval=0.01)\n"
            "np.save(sys.argv[2], np.stack([r['time'], r['plant.angle'], r['controller.u[1]']], axis=1))\n")
    out = tmp_path / "loop.npy"
    proc = subprocess.run([sys.executable, "-c", code, str(loop_fmu), str(out)], capture_output=True,
                          text=True, timeout=300, cwd=str(ROOT), check=False)
    assert proc.returncode == 0, proc.stderr[-2000:]
    res = np.load(out)
    ref = _orchestrated(fmu_dir, 1.0)[::10]
    np.testing.assert_allclose(res[:, 1], ref[:, 1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(res[:, 2], ref[:, 3], rtol=0, atol=1e-12)
