"""The master's stepping loop in C (``orchestrator/_stepper.c``) against its Python loop.

Both make the same FMI calls in the same order with the same arguments, so everything a
run produces must be equal bit for bit: trajectories of the paper systems under both
algorithms and record decimations (the C loop runs stretches between recorded steps),
scenario events falling inside a stretch, a foreign C FMU asking to end the simulation in
the middle of a step, and an FMU failing inside a stretch (same error, same recorded rows).
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from fuzzycosim.orchestrator import execution as execution_module
from fuzzycosim.orchestrator.errors import ConfigurationError, FMUError
from fuzzycosim.orchestrator.execution import MAX_STRETCH, Execution
from fuzzycosim.orchestrator.loader import load_system
from fuzzycosim.orchestrator.observer import Recorder
from fuzzycosim.orchestrator.scenario import Event, Scenario, ScenarioRunner

pytestmark = pytest.mark.skipif(execution_module._stepper is None, reason="the C stepping loop is not built")


def _run(system, fmu_dir: Path, stepping: str, *, steps: int, decimation: int = 1,
         algorithm: str | None = None, scenario: Scenario | None = None,
         record: list[str] | None = None) -> tuple[Execution, np.ndarray, BaseException | None]:
    ex = Execution(system, fmu_dir, stepping=stepping, algorithm=algorithm)
    rec = Recorder(record or ["*"], decimation=decimation)
    ex.add_observer(rec)
    if scenario is not None:
        ex.add_manipulator(ScenarioRunner(scenario))
    error = None
    try:
        ex.initialize()
        ex.step_until(ex.start_time + steps * ex.step_size)
    except FMUError as exc:
        error = exc
    data = rec.data.copy()
    ex.close()
    return ex, data, error


@pytest.mark.parametrize("name, algorithm, decimation", [
    ("pendulum-ffb", "gauss-seidel", 1), ("pendulum-ffb", "jacobi", 7),
    ("twolink-ffb", "gauss-seidel", 3), ("coop-robots", "jacobi", 1),
    ("car-fuzzy-ekf", "gauss-seidel", 10), ("car-fuzzy-ekf", "jacobi", 13),
])
def test_c_loop_equals_python_loop(name: str, algorithm: str, decimation: int, fmu_dir: Path) -> None:
    system = load_system(name)
    c, c_data, _ = _run(system, fmu_dir, "c", steps=600, decimation=decimation, algorithm=algorithm)
    py, py_data, _ = _run(system, fmu_dir, "python", steps=600, decimation=decimation, algorithm=algorithm)
    assert (c.stepping, py.stepping) == ("c", "python")
    assert c.step_index == py.step_index == 600
    assert c_data.shape == py_data.shape == (600 // decimation + 1, py_data.shape[1])
    assert np.array_equal(c_data, py_data)


def test_scenario_events_inside_a_stretch(fmu_dir: Path) -> None:
    """Events between recorded steps, off the grid, and two at one step: the C loop stops
    before each."""
    scenario = Scenario([Event(0.0123, "plant", "force", "bias", 0.5),
                         Event(0.03051, "plant", "force", "override", -1.0),
                         Event(0.03051, "controller", "x[1]", "bias", 0.01),
                         Event(0.0711, "plant", "force", "reset")])
    system = load_system("pendulum-ffb")
    c, c_data, _ = _run(system, fmu_dir, "c", steps=100, decimation=25, scenario=scenario)
    py, py_data, _ = _run(system, fmu_dir, "python", steps=100, decimation=25, scenario=scenario)
    plain = _run(system, fmu_dir, "c", steps=100, decimation=25)[1]
    assert c.stepping == "c"
    assert np.array_equal(c_data, py_data)
    assert not np.array_equal(c_data, plain)  # the events acted


def _counters(folder: Path, typed: Path, stop_at: int) -> Path:
    """Two foreign C FMUs connected by Real variables only (counter.y -> follower.u, scaled
    and offset); the counter asks to end the simulation when its count reaches ``stop_at``."""
    p = folder / "counters.yaml"
    p.write_text(f"""name: counters
stop_time: 10
step_size: 0.1
components:
  counter:
    fmu: {typed}
    parameters: {{gain: 0.5, stop_at: {stop_at}}}
  follower:
    fmu: {typed}
    parameters: {{gain: 2.0}}
connections:
  - {{from: counter.y, to: follower.u, factor: 0.25, offset: 1.0}}
""")
    return p


@pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc is not installed")
@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_foreign_fmu_ends_the_run_inside_a_stretch(typed: Path, tmp_path: Path, fmu_dir: Path,
                                                   algorithm: str) -> None:
    system = load_system(_counters(tmp_path, typed, stop_at=37))
    runs = {}
    for stepping in ("c", "python"):
        ex = Execution(system, fmu_dir, stepping=stepping, algorithm=algorithm)
        rec = Recorder(["counter.y", "follower.y"], decimation=5)
        ex.add_observer(rec)
        result = ex.run()
        runs[stepping] = (ex, rec.data.copy(), result)
    (c, c_data, c_result), (py, py_data, py_result) = runs["c"], runs["python"]
    assert c.stepping == "c"
    assert c.terminated_by == py.terminated_by == {"instance": "counter", "time": pytest.approx(3.7)}
    assert c_result.steps == py_result.steps == 37
    assert np.array_equal(c_data, py_data)
    assert np.array_equal(c.values, py.values)
    # the follower stepped in the counter's last step (the rest of that step was made)
    assert c_data[-1, 0] == pytest.approx(3.5) and c.values.shape == py.values.shape


def test_failure_inside_a_stretch_is_the_python_loops_error(fmu_dir: Path) -> None:
    """The car's plant refuses a step (a diverging run): the same error at the same time, and
    the same rows recorded before it."""
    system = load_system("car-fuzzy-ekf-paper-pose")
    c, c_data, c_error = _run(system, fmu_dir, "c", steps=3000, decimation=10,
                              record=["plant.pose*"])
    py, py_data, py_error = _run(system, fmu_dir, "python", steps=3000, decimation=10,
                                 record=["plant.pose*"])
    assert c.stepping == "c"
    assert isinstance(c_error, FMUError) and isinstance(py_error, FMUError)
    assert str(c_error) == str(py_error)
    assert c_error.time == py_error.time and c.step_index == py.step_index < 3000
    assert np.array_equal(c_data, py_data)


@pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc is not installed")
def test_discrete_connections_take_the_python_loop(typed: Path, tmp_path: Path, fmu_dir: Path) -> None:
    p = tmp_path / "discrete.yaml"
    p.write_text(f"""name: discrete
stop_time: 1
step_size: 0.1
components:
  a: {{fmu: {typed}}}
  b: {{fmu: {typed}}}
connections:
  - [a.count, b.increment]
""")
    ex = Execution(load_system(p), fmu_dir)
    ex.initialize()
    assert ex.stepping == "python"
    ex.close()
    ex = Execution(load_system(p), fmu_dir, stepping="c")
    with pytest.raises(ConfigurationError, match="stepping 'c': [ab] has Integer, Boolean or String connections"):
        ex.initialize()
    ex.close()


def test_stretches_are_bounded_for_progress_and_interrupts(fmu_dir: Path) -> None:
    ex = Execution(load_system("pendulum-fb"), fmu_dir, stepping="c", stop_time=2.5)
    seen: list[int] = []
    ex.initialize()
    ex.step_until(2.5, progress=seen.append)
    ex.close()
    assert ex.step_index == 2500
    assert seen == list(range(MAX_STRETCH, 2500, MAX_STRETCH)) + [2500]


def test_unknown_stepping_is_refused(fmu_dir: Path) -> None:
    with pytest.raises(ConfigurationError, match="stepping 'fast' is not 'auto', 'c' or 'python'"):
        Execution(load_system("pendulum-fb"), fmu_dir, stepping="fast")
