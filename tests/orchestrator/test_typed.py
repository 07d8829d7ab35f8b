"""Every FMI 2.0 type through the orchestrator, with a foreign FMU written in C
(``tests/fmus/typed``): start values of all types, Integer and Boolean connections, an
Integer output into a Real input, typed recording, an FMU that asks to terminate, and an
FMU without state support."""

from __future__ import annotations

import csv as csv_module
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from fuzzycosim.cli import main
from fuzzycosim.orchestrator.errors import SystemStructureError
from fuzzycosim.orchestrator.execution import Execution
from fuzzycosim.orchestrator.loader import load_system
from fuzzycosim.orchestrator.observer import Recorder
from fuzzycosim.orchestrator.plots import read_results_csv

HERE = Path(__file__).resolve().parent
pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc is not installed")


def _system(folder: Path, typed: Path, extra: str = "", stop: float = 1.0) -> Path:
    """counter.count (Integer) -> follower.increment (Integer); counter.odd (Boolean) ->
    follower.enable (Boolean); counter.count (Integer) -> plant.force (Real); String and
    Enumeration parameters."""
    p = folder / "mixed.yaml"
    p.write_text(f"""name: mixed
stop_time: {stop}
step_size: 0.1
components:
  counter:
    fmu: {typed}
    parameters: {{label: counting sheep, mode: up, gain: 0.5, tag: 'say "hi", twice'{extra}}}
  follower:
    fmu: {typed}
    parameters: {{mode: 1, label: "2.5"}}
  plant:
    fmu: InvertedPendulum
connections:
  - [counter.count, follower.increment]
  - [counter.odd, follower.enable]
  - [counter.parity, follower.tag]
  - {{from: counter.count, to: plant.force, factor: 0.01}}
record: ['counter.*', 'follower.*', plant.angle]
""")
    return p


def test_mixed_types_run_and_record(typed: Path, tmp_path: Path, fmu_dir: Path) -> None:
    for algorithm in ("gauss-seidel", "jacobi"):
        ex = Execution(load_system(_system(tmp_path, typed)), fmu_dir, algorithm=algorithm)
        rec = Recorder(["counter.*", "follower.*", "plant.angle"], csv_path=tmp_path / f"{algorithm}.csv")
        ex.add_observer(rec)
        ex.run()
        count = rec.series("counter.count")
        np.testing.assert_array_equal(count, np.arange(11))
        np.testing.assert_array_equal(rec.series("counter.odd"), np.arange(11) % 2)
        np.testing.assert_array_equal(rec.series("counter.y"), 0.5 * np.arange(11))
        follower = rec.series("follower.count")
        # the follower adds the counter's count while the counter's count is odd
        expected = [0]
        first = algorithm == "gauss-seidel" and ex.order.index("counter") < ex.order.index("follower")
        for k in range(10):
            src = k + 1 if first else k  # the follower reads the counter's new count if it stepped first
            expected.append(expected[-1] + (src if src % 2 else 0))
        np.testing.assert_array_equal(follower, expected)
        assert rec.series("plant.angle")[-1] != rec.series("plant.angle")[0]  # the Integer drove a Real input
        with open(tmp_path / f"{algorithm}.csv", newline="") as fh:
            last = list(csv_module.DictReader(fh))[-1]
        assert last["counter.count"] == "10" and last["counter.odd"] == "0"  # integers written as integers
        assert last["follower.count"] == str(int(expected[-1]))
        # String outputs: recorded as text, connected String to String
        parity = ["odd" if k % 2 else "even" for k in range(11)]
        assert list(rec.series("counter.parity")) == parity
        heard = list(rec.series("follower.heard"))
        assert heard[1:] == (parity[1:] if first else parity[:-1])  # the follower hears what it was last given
        assert set(rec.series("counter.heard")) == {'say "hi", twice'}  # an unconnected String input's start
        assert ex.get("counter.parity") == "even" and ex.get("counter.count") == 10.0
        csv = read_results_csv(tmp_path / f"{algorithm}.csv")
        assert list(csv["counter.parity"]) == parity and list(csv["follower.heard"]) == heard
        assert set(csv["counter.heard"]) == {'say "hi", twice'}  # quoted in the file, read back whole
        np.testing.assert_array_equal(csv["counter.count"], count)


def test_start_values_of_every_type_are_checked(typed: Path, tmp_path: Path, fmu_dir: Path) -> None:
    cases = [("mode: up", "mode: sideways", "has no item 'sideways'"),
             ("mode: up", "mode: 3", "is not one of its items"),
             ("gain: 0.5", "gain: 0.5, stop_at: 2.5", "must be an integer"),
             ("gain: 0.5", "gain: many", "is Real; 'many' is not a number")]
    for old, new, message in cases:
        p = _system(tmp_path, typed)
        p.write_text(p.read_text().replace(old, new, 1))
        ex = Execution(load_system(p), fmu_dir)
        with pytest.raises(SystemStructureError, match=message):
            ex.initialize()
        ex.close()


def test_connection_types_are_checked(typed: Path, tmp_path: Path, fmu_dir: Path) -> None:
    text = _system(tmp_path, typed).read_text().replace("[counter.odd, follower.enable]",
                                                        "[counter.y, follower.enable]")
    (tmp_path / "bad.yaml").write_text(text)
    ex = Execution(load_system(tmp_path / "bad.yaml"), fmu_dir)
    with pytest.raises(SystemStructureError, match="Real output to Boolean input"):
        ex.initialize()


def test_stop_request_ends_the_cli_run_with_exit_0(typed: Path, tmp_path: Path, fmu_dir: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    p = _system(tmp_path, typed, ", stop_at: 4")
    rc = main(["run", str(p), "--out", str(tmp_path / "out"), "--build-dir", str(fmu_dir.parent), "--no-progress"])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert "ended at t = 0.4 s: counter asked to end the simulation" in out
    info = json.loads((tmp_path / "out" / "run.json").read_text())
    assert info["status"] == "ok" and info["terminated_by"] == {"instance": "counter", "time": pytest.approx(0.4)}
    assert info["steps"] == 4
    assert {c["name"]: c["type"] for c in info["columns"]}["counter.odd"] == "Boolean"


def test_no_state_support_is_a_clear_error(typed: Path, tmp_path: Path, fmu_dir: Path) -> None:
    ex = Execution(load_system(_system(tmp_path, typed)), fmu_dir)
    ex.initialize()
    try:
        with pytest.raises(SystemStructureError, match="cannot save its state"):
            ex.save_state()
    finally:
        ex.close()


@pytest.mark.parametrize("flag, message", [
    ("canBeInstantiatedOnlyOncePerProcess", "can be instantiated only once per process"),
])
def test_capability_flags_are_checked_before_use(typed: Path, tmp_path: Path, fmu_dir: Path, flag: str,
                                                 message: str) -> None:
    import zipfile

    patched = tmp_path / "Flagged.fmu"
    with zipfile.ZipFile(typed) as src, zipfile.ZipFile(patched, "w") as out:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == "modelDescription.xml":
                flagged = f'canGetAndSetFMUstate="false" {flag}="true"'.encode()
                data = data.replace(b'canGetAndSetFMUstate="false"', flagged)
            out.writestr(info, data)
    p = _system(tmp_path, typed)
    p.write_text(p.read_text().replace(str(typed), str(patched)))
    ex = Execution(load_system(p), fmu_dir)
    with pytest.raises(SystemStructureError, match=message):
        ex.initialize()


def test_start_time_is_honoured(typed: Path, tmp_path: Path, fmu_dir: Path) -> None:
    """A run from t = 5 s: the FMUs are set up at 5 s, steps and recorded times start there,
    scenario event times are absolute; the same from YAML ``start_time`` and SSD ``startTime``."""
    from fuzzycosim.orchestrator.binding import bind
    from fuzzycosim.orchestrator.scenario import ScenarioRunner, load_scenario
    from fuzzycosim.orchestrator.ssp import read_ssp, write_ssp

    p = _system(tmp_path, typed, stop=5.5)
    p.write_text("start_time: 5\n" + p.read_text())
    (tmp_path / "sc.yaml").write_text("events:\n  - {time: 5.25, model: counter, variable: increment, "
                                      "action: override, value: 3}\n")
    system = load_system(p)
    assert system.start_time == 5.0
    write_ssp(bind(system, fmu_dir), tmp_path / "s.ssp")
    packed = read_ssp(tmp_path / "s.ssp", tmp_path / "x")
    assert packed.start_time == 5.0
    for sys_ in (system, packed):
        ex = Execution(sys_, fmu_dir)
        rec = Recorder(["counter.*"])
        ex.add_observer(rec)
        ex.add_manipulator(ScenarioRunner(load_scenario(tmp_path / "sc.yaml")))
        ex.run()
        assert ex.n_steps == 5 and ex.time == pytest.approx(5.5)
        np.testing.assert_allclose(rec.time, 5.0 + 0.1 * np.arange(6), atol=1e-12)
        np.testing.assert_allclose(rec.series("counter.clock"), rec.time, atol=1e-12)  # the FMU's own time
        # the override from t = 5.3 s (5.25 rounded up to the step grid): 1, 2, 3, then +3
        np.testing.assert_array_equal(rec.series("counter.count"), [0, 1, 2, 3, 6, 9])
    p.write_text(p.read_text().replace("stop_time: 5.5", "stop_time: 4"))
    with pytest.raises(Exception, match="stop time must be > the start time 5 s"):
        Execution(load_system(p), fmu_dir)


def test_scenario_events_on_integer_and_boolean_inputs(typed: Path, tmp_path: Path, fmu_dir: Path) -> None:
    """Events on the counter's unconnected inputs: its Integer increment biased by 2 from
    t = 0.3 s, its Boolean enable overridden to 0 from t = 0.6 s and reset at t = 0.8 s."""
    from fuzzycosim.orchestrator.scenario import ScenarioRunner, load_scenario

    (tmp_path / "sc.yaml").write_text(
        "defaults: {model: counter}\n"
        "events:\n"
        "  - {time: 0.3, variable: increment, action: bias, value: 2}\n"
        "  - {time: 0.6, variable: enable, action: override, value: 0}\n"
        "  - {time: 0.8, variable: enable, action: reset}\n")
    ex = Execution(load_system(_system(tmp_path, typed)), fmu_dir)
    rec = Recorder(["counter.count"])
    ex.add_observer(rec)
    ex.add_manipulator(ScenarioRunner(load_scenario(tmp_path / "sc.yaml")))
    ex.run()
    # steps from t = 0, 0.1, 0.2 add 1; from 0.3, 0.4, 0.5 add 3; 0.6, 0.7 nothing; 0.8, 0.9 add 3
    np.testing.assert_array_equal(rec.series("counter.count"), [0, 1, 2, 3, 6, 9, 12, 12, 12, 15, 18])
    for bad, message in (("{time: 0.1, variable: enable, action: bias, value: 1}", "cannot be biased"),
                         ("{time: 0.1, variable: increment, action: override, value: 1.5}", "needs a whole number")):
        (tmp_path / "bad.yaml").write_text(f"defaults: {{model: counter}}\nevents:\n  - {bad}\n")
        ex = Execution(load_system(_system(tmp_path, typed)), fmu_dir)
        ex.add_manipulator(ScenarioRunner(load_scenario(tmp_path / "bad.yaml")))
        with pytest.raises(SystemStructureError, match=message):
            ex.run()


def test_step_api_get_and_set_every_type(typed: Path, tmp_path: Path, fmu_dir: Path) -> None:
    """``get`` gives each output in its type's terms (a String's text); ``set_input`` sets an
    unconnected Integer, Boolean or String input between steps."""
    ex = Execution(load_system(_system(tmp_path, typed)), fmu_dir)
    ex.initialize()
    try:
        ex.step_until(0.2)
        assert ex.get("counter.count") == 2.0 and ex.get("counter.odd") == 0.0
        assert ex.get("counter.parity") == "even" and ex.get("counter.heard") == 'say "hi", twice'
        ex.set_input("counter.increment", 5)
        ex.set_input("counter.tag", "changed")
        ex.step_until(0.3)
        assert ex.get("counter.count") == 7.0 and ex.get("counter.parity") == "odd"
        assert ex.get("counter.heard") == "changed"
        ex.set_input("counter.enable", "false")
        ex.step_until(0.5)
        assert ex.get("counter.count") == 7.0
        with pytest.raises(SystemStructureError, match="must be an integer"):
            ex.set_input("counter.increment", 1.5)
    finally:
        ex.close()
