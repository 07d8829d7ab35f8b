"""`fuzzycosim export`: the whole pendulum-ffb loop as one co-simulation FMU."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy.validation import validate_fmu

from fuzzycosim.app import design_overrides, ensure_design, export_loop
from fuzzycosim.orchestrator.execution import Execution
from fuzzycosim.orchestrator.fmu import FmuInstance, load_image
from fuzzycosim.orchestrator.loader import load_system
from fuzzycosim.orchestrator.observer import Recorder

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
    """Outputs as chosen; every component parameter exposed with the system's value (the
    designed gain K included); FMU state get/set but not serialization."""
    assert validate_fmu(str(loop_fmu)) == []
    md = load_image(loop_fmu).md
    assert [v.name for v in md.modelVariables if v.causality == "output"] == SIGNALS
    params = {v.name: v for v in md.modelVariables if v.causality == "parameter"}
    assert {"plant.m", "plant.mc", "plant.n_substeps", "controller.K[1,1]", "reference.amplitude[1]"} <= set(params)
    record = ensure_design(load_system("pendulum-ffb"), ROOT / "build")
    assert float(params["controller.K[1,1]"].start) == record["parameters"]["K[1,1]"]
    assert md.coSimulation.canGetAndSetFMUstate is True
    assert md.coSimulation.canSerializeFMUstate is False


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


def test_loop_fmu_parameters_and_state(loop_fmu: Path, fmu_dir: Path) -> None:
    """A parameter set on the loop FMU reaches the inner plant (the orchestrated run with the
    same override agrees), and an FMU state saved at 1 s and restored gives the same second."""
    inst = FmuInstance("loop_params", load_image(loop_fmu))
    inst.instantiate()
    inst.setup_experiment(0.0, None)
    inst.enter_initialization_mode()
    inst.set_start("plant.m", 0.12, "test")
    inst.exit_initialization_mode()
    port = inst.make_real_port(SIGNALS, "test")
    for k in range(100):
        inst.do_step(k * 0.01, 0.01)
    state = inst.get_state()
    first = []
    for k in range(100, 200):
        inst.do_step(k * 0.01, 0.01)
        first.append(port.read().copy())
    inst.set_state(state)
    again = []
    for k in range(100, 200):
        inst.do_step(k * 0.01, 0.01)
        again.append(port.read().copy())
    np.testing.assert_array_equal(np.array(first), np.array(again))
    inst.free_state(state)
    system = load_system("pendulum-ffb")
    ov = {**design_overrides(ensure_design(system, fmu_dir.parent)), "plant.m": 0.12}
    ex = Execution(system, fmu_dir, stop_time=2.0, parameter_overrides=ov)
    r = Recorder(SIGNALS)
    ex.add_observer(r)
    ex.run()
    np.testing.assert_array_equal(np.array(first), r.data[1010::10, 1:][:100])  # t = 1.01 .. 2.0 s
    inst.terminate()
    inst.free()


def test_loop_fmu_in_a_fresh_virtualenv(loop_fmu: Path, tmp_path: Path) -> None:
    """The exported FMU runs in a new virtualenv that has only its requirements.txt installed,
    from an empty folder (no checkout on the path)."""
    import zipfile

    with zipfile.ZipFile(loop_fmu) as zf:
        reqs = zf.read("resources/requirements.txt").decode().split()
    assert "fmpy" in reqs and "numpy" in reqs
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, capture_output=True)
    py = venv / "bin" / "python"
    pip = subprocess.run([str(py), "-m", "pip", "install", "--quiet", *reqs], capture_output=True, text=True,
                         timeout=900, check=False)
    if pip.returncode != 0:
        pytest.skip(f"the requirements cannot be installed here: {pip.stderr.strip()[-300:]}")
    code = ("import sys\nfrom fmpy import simulate_fmu\n"
            "r = simulate_fmu(sys.argv[1], stop_time=0.5, step_size=0.01, output_interval=0.01)\n"
            "print(len(r), repr(float(r['plant.angle'][-1])))\n")
    work = tmp_path / "empty"
    work.mkdir()
    proc = subprocess.run([str(py), "-c", code, str(loop_fmu)], capture_output=True, text=True, timeout=300,
                          cwd=str(work), env={"PATH": "/usr/bin:/bin"}, check=False)
    assert proc.returncode == 0, proc.stderr[-2000:]
    n, angle = proc.stdout.split()
    assert int(n) == 51 and np.isfinite(float(angle))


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
