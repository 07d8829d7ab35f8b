"""Fixed-step execution: schedule, algebraic loops, integer time, algorithms, recording."""

from __future__ import annotations

import csv
import math
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from fuzzycosim.orchestrator.errors import (
    AlgebraicLoopError,
    ConfigurationError,
    FMUError,
    SystemStructureError,
)
from fuzzycosim.orchestrator.execution import NS, Execution, schedule_order, to_ns
from fuzzycosim.orchestrator.fmu import FmuInstance, load_image
from fuzzycosim.orchestrator.loader import load_system
from fuzzycosim.orchestrator.observer import Recorder
from fuzzycosim.orchestrator.structure import SystemStructure

# the plant leaves |angle| < max_angle = 0.053 rad within the first 30 ms
FAIL_OVERRIDES = {"plant.max_angle": 0.053, "disturbance.amplitude[1]": 50.0}


def write_system(tmp_path: Path, text: str, name: str = "system.yaml") -> SystemStructure:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    return load_system(path)


def pendulum_system(tmp_path: Path, controller_decimation: int = 1, stop: float = 0.01
                    ) -> SystemStructure:
    return write_system(
        tmp_path,
        f"""
        name: tmp-pendulum
        stop_time: {stop}
        step_size: 0.001
        components:
          plant:
            fmu: InvertedPendulum
            parameters: {{angle0: pi/60}}
          reference:
            fmu: ReferenceGenerator
            parameters: {{"amplitude[1]": pi/30, "omega[1]": 1.0}}
          disturbance:
            fmu: ReferenceGenerator
            parameters: {{"amplitude[1]": 0.1, "omega[1]": 2.0}}
          controller:
            fmu: FFBController
            decimation: {controller_decimation}
        connections:
          - [plant.angle, "controller.x[1]"]
          - [plant.angular_velocity, "controller.x_dot[1]"]
          - ["reference.y[1]", "controller.xd[1]"]
          - ["reference.dy[1]", "controller.xd_dot[1]"]
          - ["reference.ddy[1]", "controller.xd_ddot[1]"]
          - ["controller.u[1]", plant.force]
          - ["disturbance.y[1]", plant.disturbance]
        """,
    )


# ---------------------------------------------------------------------- schedule
def test_gauss_seidel_order_plant_first_controller_last(fmu_dir: Path) -> None:
    system = load_system("pendulum-ffb")
    images = {n: load_image(fmu_dir / f"{c.fmu}.fmu") for n, c in system.components.items()}
    order, feed = schedule_order(system, images)
    assert sorted(order) == sorted(system.components)
    assert order[0] == "plant"
    assert order[-1] == "controller"
    assert feed == {"plant": False, "reference": False, "disturbance": False, "controller": True}


def test_execution_order_after_initialize(fmu_dir: Path) -> None:
    ex = Execution(load_system("pendulum-ffb"), fmu_dir, stop_time=0.002)
    try:
        ex.initialize()
        assert ex.order[0] == "plant"
        assert ex.order[-1] == "controller"
    finally:
        ex.close()


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_inputs_hold_their_sources_initial_values_at_exit(fmu_dir: Path, algorithm: str) -> None:
    """The plant is ordered before the controller (no feedthrough from it), so it reads the
    torques' slots before the controller computes them; before the instances leave
    initialization mode every input is set again, so that the plant leaves it holding the
    controller's initial torques (as OMSimulator and ecos set them), not the empty slots."""
    ex = Execution(load_system("coop-robots"), fmu_dir, stop_time=0.002, algorithm=algorithm)
    try:
        ex.initialize()
        assert ex.schedule.init_order.index("plant") < ex.schedule.init_order.index("controller")
        plant = next(i for i in ex.instances() if i.name == "plant")
        held = plant.make_real_port([f"tau[{k}]" for k in range(1, 7)], "test").read()
        initial = np.array([ex.get(f"controller.tau[{k}]") for k in range(1, 7)])
        assert np.max(np.abs(initial)) > 1.0  # not the slots' zeros
        np.testing.assert_array_equal(held, initial)
    finally:
        ex.close()


def test_algebraic_loop_detected(tmp_path: Path, fmu_dir: Path) -> None:
    system = write_system(
        tmp_path,
        """
        name: loop
        stop_time: 0.01
        step_size: 0.001
        components:
          c1: {fmu: FFBController}
          c2: {fmu: FFBController}
        connections:
          - ["c1.u[1]", "c2.x[1]"]
          - ["c2.u[1]", "c1.x[1]"]
        """,
    )
    images = {n: load_image(fmu_dir / "FFBController.fmu") for n in system.components}
    with pytest.raises(AlgebraicLoopError) as info:
        schedule_order(system, images)
    assert set(info.value.variables) == {"c1.u[1]", "c2.x[1]", "c2.u[1]", "c1.x[1]"}

    ex = Execution(system, fmu_dir)
    with pytest.raises(AlgebraicLoopError) as info:
        ex.run()
    assert set(info.value.variables) == {"c1.u[1]", "c2.x[1]", "c2.u[1]", "c1.x[1]"}
    assert "algebraic loop" in str(info.value)


# ---------------------------------------------------------------------- time
def test_time_in_integer_nanoseconds(tmp_path: Path, fmu_dir: Path) -> None:
    ex = Execution(pendulum_system(tmp_path), fmu_dir, step_size=1e-3, stop_time=0.01)
    assert (ex.h_ns, ex.stop_ns, ex.n_steps) == (1_000_000, 10_000_000, 10)
    result = ex.run()
    assert ex.t_ns == 10_000_000
    assert isinstance(ex.t_ns, int)
    assert ex.step_index == 10
    assert ex.time == 0.01
    assert result.steps == 10
    assert result.stop_time == 0.01


def test_step_not_dividing_stop_time(tmp_path: Path, fmu_dir: Path) -> None:
    with pytest.raises(ConfigurationError, match="multiple"):
        Execution(pendulum_system(tmp_path), fmu_dir, step_size=0.003, stop_time=0.01)


@pytest.mark.parametrize("h", [0.0, -1e-3, math.nan])
def test_non_positive_step_rejected(tmp_path: Path, fmu_dir: Path, h: float) -> None:
    with pytest.raises(ConfigurationError):
        Execution(pendulum_system(tmp_path), fmu_dir, step_size=h, stop_time=0.01)


def test_to_ns() -> None:
    assert to_ns(1e-3, "h") == 1_000_000
    assert to_ns(20.0, "stop") == 20 * NS
    with pytest.raises(ConfigurationError, match="nanoseconds"):
        to_ns(1e-10, "h")
    with pytest.raises(ConfigurationError, match="not finite"):
        to_ns(math.inf, "h")


# ---------------------------------------------------------------------- algorithms
def _record_run(system: SystemStructure, fmu_dir: Path, **kw) -> Recorder:  # noqa: ANN003
    ex = Execution(system, fmu_dir, **kw)
    rec = Recorder(["*"])
    ex.add_observer(rec)
    ex.run()
    return rec


def test_jacobi_and_gauss_seidel_differ_but_close(fmu_dir: Path) -> None:
    system = load_system("pendulum-ffb")
    gs = _record_run(system, fmu_dir, stop_time=0.05, algorithm="gauss-seidel")
    ja = _record_run(system, fmu_dir, stop_time=0.05, algorithm="jacobi")
    a_gs, a_ja = gs.series("plant.angle"), ja.series("plant.angle")
    assert len(a_gs) == len(a_ja) == 51
    assert not np.array_equal(a_gs, a_ja)
    assert np.max(np.abs(a_gs - a_ja)) < 1e-3

    # GS: the controller (stepped last) sees the plant and reference at t + h;
    # Jacobi: it sees them at t (one base step older).
    e_gs, e_ja = gs.series("controller.e[1]"), ja.series("controller.e[1]")
    y_gs, y_ja = gs.series("reference.y[1]"), ja.series("reference.y[1]")
    np.testing.assert_array_equal(e_gs[1:], y_gs[1:] - a_gs[1:])
    np.testing.assert_array_equal(e_ja[1:], y_ja[:-1] - a_ja[:-1])


def test_unknown_algorithm_rejected(fmu_dir: Path) -> None:
    with pytest.raises(ConfigurationError):
        Execution(load_system("pendulum-ffb"), fmu_dir, stop_time=0.01, algorithm="newton")


# ---------------------------------------------------------------------- failures
def test_recorder_keeps_rows_written_before_failure(tmp_path: Path, fmu_dir: Path) -> None:
    ex = Execution(
        load_system("pendulum-ffb"), fmu_dir, stop_time=1.0, parameter_overrides=FAIL_OVERRIDES
    )
    csv_path = tmp_path / "results.csv"
    ex.add_observer(Recorder(["plant.*", "controller.u[1]"], 1, csv_path))
    with pytest.raises(FMUError) as info:
        ex.run()
    err = info.value
    assert err.instance == "plant"
    assert err.function == "fmi2DoStep"
    assert err.status == 2
    assert err.time is not None and 0.0 < err.time < 1.0

    with csv_path.open(newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["time", "plant.angle", "plant.angular_velocity", "controller.u[1]"]
    data = np.array(rows[1:], dtype=float)
    assert len(data) > 1
    np.testing.assert_allclose(np.diff(data[:, 0]), 1e-3, rtol=1e-9)
    # rows up to the failure time: the last row holds the state the failing step started from
    assert data[-1, 0] == pytest.approx(err.time, abs=1e-12)
    assert np.all(np.abs(data[:, 1]) < 0.053)
    assert ex.step_index == len(data) - 1


def test_failure_error_carries_the_plants_message(fmu_dir: Path) -> None:
    ex = Execution(
        load_system("pendulum-ffb"), fmu_dir, stop_time=1.0, parameter_overrides=FAIL_OVERRIDES
    )
    with pytest.raises(FMUError) as info:
        ex.run()
    assert any("pendulum left its region" in m for m in info.value.log), info.value.log
    assert "max_angle" in str(info.value)


def test_log_messages_reach_their_own_instance(fmu_dir: Path) -> None:
    img = load_image(fmu_dir / "InvertedPendulum.fmu")
    a, b = FmuInstance("a", img), FmuInstance("b", img)
    try:
        for inst in (a, b):
            inst.instantiate()
            inst.setup_experiment(0.0, None)
            inst.enter_initialization_mode()
            inst.exit_initialization_mode()
        a.make_real_port(["force"], "test").write([math.nan])
        with pytest.raises(FMUError):
            a.do_step(0.0, 1e-3)
        assert b.log == []
        assert any("input force" in m for m in a.log)
    finally:
        a.free()
        b.free()


COLLECTED = """
import gc, math, sys
from pathlib import Path
from fmpy.fmi2 import FMU2Slave
from fuzzycosim.orchestrator.fmu import FmuInstance, load_image
img = load_image(Path(sys.argv[1]))
a = FmuInstance("a", img)
a.instantiate()
a.free()
del a
gc.collect()
junk = [bytearray(200) for _ in range(100000)]
f = FMU2Slave(guid=img.md.guid, unzipDirectory=str(img.unzip_dir),
              modelIdentifier="InvertedPendulum", instanceName="x")
f.instantiate(loggingOn=True)
f.setupExperiment(startTime=0.0)
f.enterInitializationMode()
f.exitInitializationMode()
vr = {v.name: v.valueReference for v in img.md.modelVariables}
f.setReal([vr["force"]], [math.nan])
try:
    f.doStep(0.0, 1e-3)
except Exception:
    pass
f.fmi2FreeInstance(f.component)
print("survived")
"""


def test_logging_after_instance_is_collected(fmu_dir: Path) -> None:
    # in a child process: the failure mode is a crash
    proc = subprocess.run(
        [sys.executable, "-c", COLLECTED, str(fmu_dir / "InvertedPendulum.fmu")],
        capture_output=True, text=True, timeout=60, check=False,
        cwd=Path(__file__).resolve().parents[2],
    )
    assert proc.returncode == 0, f"child exited with {proc.returncode}: {proc.stderr[-500:]}"
    assert "survived" in proc.stdout


def test_bad_override_names_unknown_component(fmu_dir: Path) -> None:
    ex = Execution(
        load_system("pendulum-ffb"), fmu_dir, stop_time=0.01,
        parameter_overrides={"nosuch.m": 1.0},
    )
    with pytest.raises(SystemStructureError, match="nosuch"):
        ex.run()


# ---------------------------------------------------------------------- decimation
def test_decimation(tmp_path: Path, fmu_dir: Path) -> None:
    system = pendulum_system(tmp_path, controller_decimation=2, stop=0.02)
    ex = Execution(system, fmu_dir)
    rec = Recorder(["*"])
    ex.add_observer(rec)
    ex.run()
    assert ex.step_index == 20
    assert ex.metadata()["decimation"] == {
        "plant": 1, "reference": 1, "disturbance": 1, "controller": 2
    }
    u = rec.series("controller.u[1]")
    angle = rec.series("plant.angle")
    assert len(u) == 21
    # the controller steps at even base steps only: its output is held over two rows
    np.testing.assert_array_equal(u[1::2], u[2::2])
    assert len(set(u[1::2])) == 10
    assert len(set(angle)) == 21  # the plant moves at every base step


def test_decimated_step_must_divide_stop_time(tmp_path: Path, fmu_dir: Path) -> None:
    system = pendulum_system(tmp_path, controller_decimation=2, stop=0.011)
    with pytest.raises(ConfigurationError, match="controller"):
        Execution(system, fmu_dir)


def test_observers_get_a_read_only_view_and_manipulators_an_input_handle(fmu_dir: Path) -> None:
    """An observer can read the clock and the outputs but not change them; a manipulator
    can manipulate inputs but not reach the instances or the output vector."""
    from fuzzycosim.orchestrator.views import ExecutionView, InputModifier

    seen: dict[str, object] = {}

    class Probe:
        def start(self, view: ExecutionView) -> None:
            seen["view"] = view

        def observe(self, t_ns: int, step_index: int, view: ExecutionView) -> None:
            seen["angle"] = view.values[view.slot("plant.angle")]
            try:
                view.values[0] = 99.0
            except ValueError:
                seen["refused"] = True

        def finish(self, view: ExecutionView, error: BaseException | None) -> None:
            seen["steps"] = view.step_index

    class Kick:
        def start(self, modifier: InputModifier) -> None:
            seen["modifier"] = modifier
            modifier.check_manipulable("plant.disturbance")

        def before_step(self, modifier: InputModifier) -> None:
            if modifier.step_index == 2:
                modifier.bias("plant.disturbance", 1.0)

    ex = Execution(load_system("pendulum-ffb"), fmu_dir, stop_time=0.005)
    ex.add_observer(Probe())
    ex.add_manipulator(Kick())
    ex.run()
    assert isinstance(seen["view"], ExecutionView) and isinstance(seen["modifier"], InputModifier)
    assert seen["refused"] and seen["steps"] == 5
    assert not hasattr(seen["view"], "manipulate") and not hasattr(seen["modifier"], "values")
    assert not hasattr(seen["view"], "_comps") and not hasattr(seen["modifier"], "instances")
