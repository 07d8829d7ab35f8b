"""FMI 3.0 co-simulation FMUs in the orchestrator, with a foreign FMI 3.0 FMU written in C
(``tests/fmus/typed3``: arrays, Float64, Int32, Int64 enumeration, Boolean, String,
termination through ``fmi3DoStep``): alone, mixed with FMI 2.0 FMUs in one system, from an
SSD, and under both algorithms."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from fuzzycosim.cli import main
from fuzzycosim.orchestrator.errors import SystemStructureError
from fuzzycosim.orchestrator.execution import Execution
from fuzzycosim.orchestrator.fmu import load_image
from fuzzycosim.orchestrator.loader import load_system
from fuzzycosim.orchestrator.observer import Recorder

HERE = Path(__file__).resolve().parent
pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc is not installed")


def test_fmi3_variables_are_scalars_and_array_elements(typed3: Path) -> None:
    img = load_image(typed3)
    assert img.fmi3
    v = img.variables
    assert [n for n in v if n.startswith(("u", "y", "K"))] == ["u[1]", "u[2]", "y[1]", "y[2]",
                                                               "K[1,1]", "K[1,2]", "K[2,1]", "K[2,2]"]
    assert (v["K[2,1]"].type, v["K[2,1]"].fmi3_type, v["K[2,1]"].offset, v["K[2,1]"].size) == ("Real", "Float64", 2, 4)
    assert [v[n].start for n in ("K[1,1]", "K[1,2]", "K[2,1]", "K[2,2]")] == ["1", "0", "0", "1"]
    assert (v["count"].type, v["mode"].type, v["odd"].type, v["parity"].type) == (
        "Integer", "Enumeration", "Boolean", "String")
    assert "time" not in v  # the independent variable is the master's clock
    assert img.feedthrough()["y[1]"] == {"u[1]", "u[2]"} and img.feedthrough()["count"] == set()


def _mixed(folder: Path, typed: Path, typed3: Path, extra: str = "", stop: float = 1.0) -> Path:
    """An FMI 2.0 counter drives an FMI 3.0 follower (Integer -> Int32, Boolean -> Boolean,
    Real -> one element of a Float64 array input); the follower's array output drives an
    FMI 2.0 pendulum."""
    p = folder / "mixed3.yaml"
    p.write_text(f"""name: mixed3
stop_time: {stop}
step_size: 0.1
components:
  counter:
    fmu: {typed}
    parameters: {{gain: 0.5}}
  follower:
    fmu: {typed3}
    parameters: {{gain: 2, mode: up, label: three, "K[1,2]": 0.25, "u[2]": 4.0{extra}}}
  plant:
    fmu: InvertedPendulum
connections:
  - [counter.count, follower.increment]
  - [counter.odd, follower.enable]
  - [counter.y, "follower.u[1]"]
  - {{from: "follower.y[2]", to: plant.force, factor: 0.001}}
record: ['counter.*', 'follower.*', plant.angle]
""")
    return p


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_mixed_fmi2_and_fmi3_system(typed: Path, typed3: Path, tmp_path: Path, fmu_dir: Path,
                                    algorithm: str) -> None:
    ex = Execution(load_system(_mixed(tmp_path, typed, typed3)), fmu_dir, algorithm=algorithm)
    rec = Recorder(["counter.*", "follower.*", "plant.angle"], csv_path=tmp_path / "r.csv")
    ex.add_observer(rec)
    ex.run()
    count = rec.series("counter.count")
    np.testing.assert_array_equal(count, np.arange(11))
    first = algorithm == "gauss-seidel" and ex.order.index("counter") < ex.order.index("follower")
    expected, u1 = [0], [0.0]
    for k in range(10):  # the follower adds the counter's count while it is odd (as the FMI 2.0 follower does)
        src = k + 1 if first else k
        expected.append(expected[-1] + (src if src % 2 else 0))
        u1.append(0.5 * src)
    fc = rec.series("follower.count")
    np.testing.assert_array_equal(fc, expected)
    # y = gain*count + K u, K = [[1, 0.25], [0, 1]]: u[2] = 4 held (its start), u[1] connected
    np.testing.assert_allclose(rec.series("follower.y[1]")[1:], 2 * fc[1:] + np.array(u1[1:]) + 0.25 * 4.0)
    np.testing.assert_allclose(rec.series("follower.y[2]")[1:], 2 * fc[1:] + 4.0)
    assert list(rec.series("follower.parity")) == ["odd" if c % 2 else "even" for c in fc]
    np.testing.assert_array_equal(rec.series("follower.odd"), fc % 2)
    np.testing.assert_allclose(rec.series("follower.clock"), rec.time, atol=1e-12)
    assert rec.series("plant.angle")[-1] != rec.series("plant.angle")[0]  # the FMI 3.0 array drove the FMI 2.0 plant
    assert ex.get("follower.parity") in ("odd", "even")
    assert ex._comps["follower"].inst.log[0] == "[OK] label 'three', mode 1"  # its own log, start values applied


def test_fmi3_termination_ends_the_cli_run_with_exit_0(typed: Path, typed3: Path, tmp_path: Path, fmu_dir: Path,
                                                       capsys: pytest.CaptureFixture[str]) -> None:
    p = _mixed(tmp_path, typed, typed3, ", stop_at: 4")
    rc = main(["run", str(p), "--out", str(tmp_path / "out"), "--build-dir", str(fmu_dir.parent), "--no-progress"])
    out = capsys.readouterr().out
    assert rc == 0, out
    info = json.loads((tmp_path / "out" / "run.json").read_text())
    assert info["status"] == "ok" and info["terminated_by"]["instance"] == "follower"
    types = {c["name"]: c["type"] for c in info["columns"]}
    assert (types["follower.count"], types["follower.parity"], types["follower.y[1]"]) == ("Integer", "String", "Real")


def test_fmi3_start_values_are_checked_and_state_support_is_named(typed: Path, typed3: Path, tmp_path: Path,
                                                                 fmu_dir: Path) -> None:
    for old, new, message in (("mode: up", "mode: sideways", "has no item 'sideways'"),
                              ("gain: 2,", "gain: 2, stop_at: 3000000000,",
                               r"outside the FMI Int32 range \[-2147483648, 2147483647\]"),
                              ("gain: 2,", "gain: 2, K: 1,", "has no variable 'K'")):
        p = _mixed(tmp_path, typed, typed3)
        p.write_text(p.read_text().replace(old, new, 1))
        ex = Execution(load_system(p), fmu_dir)
        with pytest.raises(SystemStructureError, match=message):
            ex.initialize()
        ex.close()
    ex = Execution(load_system(_mixed(tmp_path, typed, typed3)), fmu_dir)
    ex.initialize()
    try:
        with pytest.raises(SystemStructureError, match="component follower: Typed3 cannot save its state"):
            ex._comps["follower"].inst.get_state()
    finally:
        ex.close()


def test_fmi3_fmu_in_an_ssd_and_from_a_start_time(typed3: Path, tmp_path: Path, fmu_dir: Path) -> None:
    from fuzzycosim.orchestrator.ssp import read_ssd

    shutil.copy(typed3, tmp_path / "Typed3.fmu")
    (tmp_path / "s.ssd").write_text("""<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription name="fmi3" version="1.0"
    xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"
    xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations">
  <ssd:System name="fmi3">
    <ssd:Elements>
      <ssd:Component name="a" source="Typed3.fmu">
        <ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>
          <ssv:ParameterSet version="1.0" name="p"><ssv:Parameters>
            <ssv:Parameter name="K[2,2]"><ssv:Real value="3"/></ssv:Parameter>
            <ssv:Parameter name="mode"><ssv:Enumeration value="down"/></ssv:Parameter>
          </ssv:Parameters></ssv:ParameterSet>
        </ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>
      </ssd:Component>
      <ssd:Component name="b" source="Typed3.fmu"/>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="a" startConnector="y[2]" endElement="b" endConnector="u[2]"/>
    </ssd:Connections>
  </ssd:System>
  <ssd:DefaultExperiment startTime="2" stopTime="2.5">
    <ssd:Annotations><ssc:Annotation type="com.opensimulationplatform">
      <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="0.1"/></osp:Algorithm>
    </ssc:Annotation></ssd:Annotations>
  </ssd:DefaultExperiment>
</ssd:SystemStructureDescription>
""")
    system = read_ssd(tmp_path / "s.ssd")
    ex = Execution(system, fmu_dir)
    rec = Recorder(["a.count", "a.y[2]", "b.count", "b.y[2]", "b.clock"])
    ex.add_observer(rec)
    ex.run()
    np.testing.assert_array_equal(rec.series("a.count"), -np.arange(6))  # counting down
    np.testing.assert_allclose(rec.series("b.clock"), 2.0 + 0.1 * np.arange(6), atol=1e-12)
    a_y2 = rec.series("a.y[2]")
    np.testing.assert_allclose(a_y2, rec.series("a.count"))  # K[2,2] = 3 times u[2] = 0
    # an SSD's algorithm is Jacobi: b reads a's output of the step before
    np.testing.assert_allclose(rec.series("b.y[2]")[1:], rec.series("b.count")[1:] + a_y2[:-1])


def test_whole_array_connection(typed3: Path, tmp_path: Path, fmu_dir: Path) -> None:
    """``a.y -> b.u`` connects the arrays element by element (Gauss-Seidel: b reads a's new
    values); arrays of different shapes are a one-line error."""
    p = tmp_path / "arrays.yaml"
    p.write_text(f"""name: arrays
stop_time: 0.3
step_size: 0.1
components:
  a: {{fmu: {typed3}, parameters: {{gain: 1.5}}}}
  b: {{fmu: {typed3}, parameters: {{gain: 0}}}}
connections:
  - [a.y, b.u]
""")
    ex = Execution(load_system(p), fmu_dir)
    rec = Recorder(["a.y[1]", "a.y[2]", "b.y[1]", "b.y[2]"])
    ex.add_observer(rec)
    ex.run()
    assert sorted(c.target for c in ex.system.connections) == ["b.u[1]", "b.u[2]"]
    np.testing.assert_allclose(rec.series("a.y[1]"), 1.5 * np.arange(4))
    for i in (1, 2):
        np.testing.assert_array_equal(rec.series(f"b.y[{i}]"), rec.series(f"a.y[{i}]"))
    p.write_text(p.read_text().replace("[a.y, b.u]", "[a.y, b.K]"))
    with pytest.raises(SystemStructureError, match=r"a.y -> b.K: the arrays have different shapes \(2 and 4"):
        Execution(load_system(p), fmu_dir).initialize()


def test_system_with_fmi3_fmus_packs_as_ssp(typed: Path, typed3: Path, tmp_path: Path, fmu_dir: Path) -> None:
    """The SSP writer gives FMI 3.0 components a connector per scalar and array element
    (SSP 1.0 types: Float64 as Real, Int32 as Integer); the packed system runs as the YAML one."""
    from fuzzycosim.orchestrator.binding import bind
    from fuzzycosim.orchestrator.ssp import read_ssp, write_ssp

    system = load_system(_mixed(tmp_path, typed, typed3))
    text = write_ssp(bind(system, fmu_dir), tmp_path / "m.ssp").ssd.decode()
    assert '<ssd:Connector name="y[2]" kind="output">' in text and "Float64" not in text
    packed = read_ssp(tmp_path / "m.ssp", tmp_path / "x")
    record = ["follower.count", "follower.y[1]", "follower.parity", "plant.angle"]
    runs = []
    for sys_ in (system, packed):
        ex = Execution(sys_, fmu_dir)
        rec = Recorder(record)
        ex.add_observer(rec)
        ex.run()
        runs.append(rec)
    for name in record:
        assert list(runs[0].series(name)) == list(runs[1].series(name)), name
