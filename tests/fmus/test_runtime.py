"""The FMU runtime (``fmus/runtime``) in a Python host: statuses, messages, interrupts,
per-instance logging, status queries, and the direct read/write path against the slaves'
own methods."""

from __future__ import annotations

import ctypes
import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

from fuzzycosim.fmus.builder import FmuSource, build_fmu
from fuzzycosim.orchestrator.errors import FMUError
from fuzzycosim.orchestrator.fmu import FmuInstance, load_image

HERE = Path(__file__).resolve().parent


@pytest.fixture(scope="module")
def faulty(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The Faulty test FMU (``tests/fmus/faulty``), built with the project's runtime."""
    spec = importlib.util.spec_from_file_location("faulty_model", HERE / "faulty" / "model.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    out = tmp_path_factory.mktemp("faulty")
    return build_fmu(FmuSource("faulty", module.FaultySlave, HERE / "faulty"), out).path


def _started(path: Path, name: str) -> FmuInstance:
    inst = FmuInstance(name, load_image(path))
    inst.instantiate()
    inst.setup_experiment(0.0, None)
    inst.enter_initialization_mode()
    inst.exit_initialization_mode()
    return inst


def test_exception_in_step_is_error_with_type_message_and_frame(faulty: Path) -> None:
    inst = _started(faulty, "div")
    x = inst.make_real_port(["x"], "test")
    x.write([13.0])
    with pytest.raises(FMUError) as info:
        inst.do_step(0.0, 1e-3)
    assert info.value.status == 3 and not inst.fatal  # fmi2Error, not fatal
    line = next(m for m in inst.log if "ZeroDivisionError" in m)
    assert line == "[ERROR] fmi2DoStep: ZeroDivisionError: float division by zero (at model.py:16 in _divide)"
    inst.free()
    again = _started(faulty, "div2")  # a new instance of the same FMU works
    again.do_step(0.0, 1e-3)
    again.terminate()
    again.free()


def test_after_an_error_the_instance_is_freed_not_terminated(faulty: Path) -> None:
    """FMI 2.0 allows only free and reset after fmi2Error: the host side does not call
    fmi2Terminate then (the runtime would refuse it with a second error line)."""
    inst = _started(faulty, "err_free")
    x = inst.make_real_port(["x"], "test")
    x.write([13.0])
    with pytest.raises(FMUError):
        inst.do_step(0.0, 1e-3)
    assert inst.errored and not inst.fatal
    n = len(inst.log)
    inst.terminate()  # skipped: no call reaches the FMU
    assert len(inst.log) == n and not any("fmi2Terminate" in m for m in inst.log)
    inst.reset()  # reset is allowed and leaves the error state
    assert not inst.errored
    inst.free()


def test_keyboard_interrupt_is_handed_back_to_the_host(faulty: Path) -> None:
    inst = _started(faulty, "intr")
    inst.make_real_port(["x"], "test").write([7.0])
    with pytest.raises(KeyboardInterrupt):
        inst.do_step(0.0, 1e-3)
    assert any("interrupted; the interrupt is handed back to the host" in m for m in inst.log)
    inst.free()


def test_messages_go_to_the_instance_that_logged_them(faulty: Path) -> None:
    a, b = _started(faulty, "same"), _started(faulty, "same")  # one name, two instances
    a.make_real_port(["x"], "test").write([math.nan])
    with pytest.raises(FMUError):
        a.do_step(0.0, 1e-3)
    b.do_step(0.0, 1e-3)
    assert any("not finite" in m for m in a.log)
    assert not any("not finite" in m for m in b.log)
    for inst in (a, b):
        inst.free()


def test_status_queries(faulty: Path) -> None:
    """fmi2GetRealStatus(fmi2LastSuccessfulTime) and fmi2GetBooleanStatus(fmi2Terminated),
    which fmusim asks after a discarded step."""
    inst = _started(faulty, "status")
    fns = inst._fmu._functions
    real = ctypes.c_double()
    flag = ctypes.c_int()
    get_real_status = fns["fmi2GetRealStatus"]
    get_bool_status = fns["fmi2GetBooleanStatus"]
    inst.do_step(0.0, 1e-3)
    assert get_real_status(inst.handle, 2, ctypes.byref(real)) == 0 and real.value == 1e-3  # lastSuccessfulTime
    assert get_bool_status(inst.handle, 3, ctypes.byref(flag)) == 0 and flag.value == 0  # terminated
    inst.make_real_port(["x"], "test").write([5.0])
    do_step = fns["fmi2DoStep"]
    assert do_step(inst.handle, 1e-3, 1e-3, 1) == 2  # fmi2Discard: the slave asks to stop
    assert get_bool_status(inst.handle, 3, ctypes.byref(flag)) == 0 and flag.value == 1
    assert inst.asks_to_terminate()
    inst.terminate()
    inst.free()


def test_a_refused_step_tried_again_unchanged_ends_the_simulation(faulty: Path) -> None:
    """A discarded step reports fmi2Terminated = false (the host may change something);
    the same step tried again from the same state with the same values set is refused
    again and fmi2Terminated turns true, with the reason in the log (fmusim and fmpy retry
    a discarded step while it is false). Other inputs, or a reset, are a new attempt."""
    inst = _started(faulty, "retry")
    fns = inst._fmu._functions
    flag = ctypes.c_int()
    do_step, get_bool_status = fns["fmi2DoStep"], fns["fmi2GetBooleanStatus"]
    x = inst.make_real_port(["x"], "test")

    def terminated() -> int:
        assert get_bool_status(inst.handle, 3, ctypes.byref(flag)) == 0
        return flag.value

    x.write([math.nan])
    assert do_step(inst.handle, 0.0, 1e-3, 1) == 2 and terminated() == 0
    x.write([math.inf])  # other inputs: a new attempt
    assert do_step(inst.handle, 0.0, 1e-3, 1) == 2 and terminated() == 0
    assert do_step(inst.handle, 0.0, 2e-3, 1) == 2 and terminated() == 0  # another step size
    assert not any("refused again" in m for m in inst.log)
    assert do_step(inst.handle, 0.0, 2e-3, 1) == 2 and terminated() == 1  # unchanged
    line = next(m for m in inst.log if "refused again" in m)
    assert line == ("[ERROR] fmi2DoStep: the step from t = 0 s (h = 0.002 s) was refused again from the same "
                    "state with the same inputs, so it cannot succeed: the FMU ends the simulation "
                    "(fmi2Terminated = fmi2True)")
    inst.reset()
    inst.setup_experiment(0.0, None)
    inst.enter_initialization_mode()
    inst.exit_initialization_mode()
    assert terminated() == 0
    x.write([1.0])
    assert do_step(inst.handle, 0.0, 1e-3, 1) == 0 and terminated() == 0
    inst.terminate()
    inst.free()


def test_integer_outside_32_bits_is_an_error_not_a_wrapped_value(faulty: Path,
                                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    """An Integer the slave gives that does not fit fmi2Integer (32 bits) is fmi2Error with
    the value in the log, never the low 32 bits of it."""
    import sys

    first = _started(faulty, "int_first")  # loads the slave class into this process
    cls = next(m.SLAVE_CLASS for m in list(sys.modules.values())
               if getattr(getattr(m, "SLAVE_CLASS", None), "fmu_name", None) == "Faulty")
    monkeypatch.setattr(cls, "get_integer", lambda self, vrs: [2**40 + 5] * len(vrs))
    inst = _started(faulty, "int")
    vr = (ctypes.c_uint * 1)(0)
    out = (ctypes.c_int * 1)()
    assert inst._fmu._functions["fmi2GetInteger"](inst.handle, vr, 1, out) == 3
    assert any("value reference 0 holds 1099511627781, outside the 32-bit Integer range" in m for m in inst.log)
    monkeypatch.setattr(cls, "get_integer", lambda self, vrs: [-(2**31)] * len(vrs))
    edge = _started(faulty, "int_edge")
    assert edge._fmu._functions["fmi2GetInteger"](edge.handle, vr, 1, out) == 0 and out[0] == -(2**31)
    for i in (first, inst, edge):
        i.free()


def test_direct_access_equals_the_slave_methods(faulty: Path) -> None:
    """Reads and writes the runtime makes directly while stepping (fmi_fast_access) give what
    the slave's get_real/set_real give; writing an output or reading an unknown reference
    still fails through the slave."""
    inst = _started(faulty, "fast")
    x = inst.make_real_port(["x"], "test")
    out = inst.make_real_port(["y", "v[1]", "v[2]", "v[3]"], "test")
    for k in range(20):
        x.write([0.37 * k - 1.1])
        inst.do_step(k * 1e-3, 1e-3)
        xv = 0.37 * k - 1.1
        np.testing.assert_array_equal(out.read(), [2 * xv, xv, 2 * xv, 3 * xv])
    with pytest.raises(FMUError, match="fmi2SetReal"):
        inst.make_real_port(["y"], "test").write([1.0])
    bad = (ctypes.c_uint * 1)(999)
    buf = (ctypes.c_double * 1)()
    assert inst._fmu._functions["fmi2GetReal"](inst.handle, bad, 1, buf) == 3
    inst.free()


def test_fixed_parameter_after_initialization_is_refused(faulty: Path) -> None:
    inst = _started(faulty, "fixed")
    with pytest.raises(FMUError) as info:
        inst.make_real_port(["gain"], "test").write([3.0])
    assert info.value.status == 3
    assert any("parameter gain is fixed" in m for m in inst.log)
    inst.free()


def test_run_ends_where_an_fmu_asks_to_terminate(faulty: Path, tmp_path: Path) -> None:
    """An FMU that asks to end the simulation (fmi2Discard + fmi2Terminated, as the
    Reference FMU Stair does) ends the run there without error, under both algorithms;
    the run records which instance asked and when."""
    from fuzzycosim.orchestrator.execution import Execution
    from fuzzycosim.orchestrator.loader import load_system
    from fuzzycosim.orchestrator.observer import Recorder
    from fuzzycosim.orchestrator.scenario import ScenarioRunner, load_scenario

    (tmp_path / "sys.yaml").write_text(
        "name: stopper\nstop_time: 1.0\nstep_size: 0.01\n"
        f"components:\n  f: {{fmu: {faulty}}}\n  g: {{fmu: {faulty}}}\n"
        "connections:\n  - [f.y, g.x]\nrecord: ['*']\n")
    (tmp_path / "sc.yaml").write_text(
        "events:\n  - {time: 0.5, model: f, variable: x, action: override, value: 5.0}\n")
    for algorithm in ("gauss-seidel", "jacobi"):
        ex = Execution(load_system(tmp_path / "sys.yaml"), tmp_path, algorithm=algorithm)
        rec = Recorder(["*"])
        ex.add_observer(rec)
        ex.add_manipulator(ScenarioRunner(load_scenario(tmp_path / "sc.yaml")))
        result = ex.run()
        assert result.error is None
        assert ex.terminated_by == {"instance": "f", "time": pytest.approx(0.51)}
        assert ex.step_index == 51 and rec.time[-1] == pytest.approx(0.51)
        assert ex.metadata()["terminated_by"]["instance"] == "f"
        with pytest.raises(Exception, match="asked to end the simulation"):
            ex.step()


def test_call_order_on_the_error_path_and_capability_flags(faulty: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """An instance left in initialization mode is freed without fmi2Terminate (FMI 2.0
    forbids it there); fmi2GetFMUstate is refused by the master when the model
    description does not declare canGetAndSetFMUstate."""
    from fuzzycosim.orchestrator.errors import SystemStructureError

    img = load_image(faulty)
    inst = FmuInstance("in_init", img)
    inst.instantiate()
    inst.setup_experiment(0.0, None)
    inst.enter_initialization_mode()
    inst.terminate()
    assert not inst._terminated and not any("ERROR" in m for m in inst.log)
    inst.free()
    monkeypatch.setattr(img.md.coSimulation, "canGetAndSetFMUstate", False)
    other = _started(faulty, "no_state")
    with pytest.raises(SystemStructureError, match="cannot save its state .canGetAndSetFMUstate is not true"):
        other.get_state()
    other.terminate()
    other.free()
