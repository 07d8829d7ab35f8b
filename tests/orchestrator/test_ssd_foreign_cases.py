"""What third-party SSP files contain and the reader handled badly: a system without
components, connections written end to start, Binary connections, 64-bit integers beyond
2**53, no base step, variables without a unit, several missing FMUs."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from test_ssd_interop import NESTED

from fuzzycosim.cli import main
from fuzzycosim.orchestrator.errors import ConfigurationError, SystemStructureError
from fuzzycosim.orchestrator.execution import Execution
from fuzzycosim.orchestrator.loader import load_system
from fuzzycosim.orchestrator.plan import explain_schedule
from fuzzycosim.orchestrator.ssp import read_ssd

HEAD = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription name="{name}" version="{version}"
    xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"
    xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations">
  <ssd:System name="{name}">
{body}
  </ssd:System>
  <ssd:DefaultExperiment startTime="0" stopTime="0.3">
{experiment}
  </ssd:DefaultExperiment>
</ssd:SystemStructureDescription>
"""
BASE_STEP = """    <ssd:Annotations>
      <ssc:Annotation type="com.opensimulationplatform">
        <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="0.1"/></osp:Algorithm>
      </ssc:Annotation>
    </ssd:Annotations>"""


def _ssd(folder: Path, body: str, name: str = "foreign", version: str = "1.0", experiment: str = BASE_STEP) -> Path:
    p = folder / f"{name}.ssd"
    p.write_text(HEAD.format(name=name, version=version, body=body, experiment=experiment))
    return p


def _initialize(system: object, fmu_dir: Path) -> None:
    """Load, instantiate and initialize a system (FMUs bound then), then close it."""
    ex = Execution(system, fmu_dir)
    try:
        ex.initialize()
    finally:
        ex.close()


def _cli(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str]:
    rc = main(list(args))
    return rc, capsys.readouterr().err.strip()


# ---------------------------------------------------------------- no components
def test_system_without_components_is_one_clear_line(tmp_path: Path, fmu_dir: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    """``plan`` said ``internal error: ValueError: max() arg is an empty sequence``, ``run``
    ``record pattern '*' matches no output``."""
    p = _ssd(tmp_path, "", name="hollow")  # no ssd:Elements (an empty one is a schema error)
    expected = "fuzzycosim: error: hollow.ssd: system 'hollow' has no components (nothing to simulate)"
    with pytest.raises(SystemStructureError, match="has no components"):
        read_ssd(p)
    _ssd(tmp_path, '    <ssd:Elements><ssd:System name="sub"/></ssd:Elements>', name="nest")  # subsystems only
    with pytest.raises(SystemStructureError, match="system 'nest' has no components"):
        read_ssd(tmp_path / "nest.ssd")
    build = str(fmu_dir.parent)
    assert _cli(capsys, "plan", str(p), "--build-dir", build) == (2, expected)
    assert _cli(capsys, "run", str(p), "--build-dir", build, "--out", str(tmp_path / "r"),
                "--no-progress") == (2, expected)


# ---------------------------------------------------------------- direction
def _reversed(s: str) -> str:
    """NESTED with connections written from their target to their source: inside the
    subsystem (a component input fed by the subsystem's input; the subsystem's output fed
    by a component output) and at the root (the root's output fed by the subsystem)."""
    swaps = [
        ('<ssd:Connection startConnector="push" endElement="plant" endConnector="force"/>',
         '<ssd:Connection startElement="plant" startConnector="force" endConnector="push"/>'),
        ('<ssd:Connection startElement="plant" startConnector="angle" endConnector="angle"/>',
         '<ssd:Connection startConnector="angle" endElement="plant" endConnector="angle"/>'),
        ('<ssd:Connection startElement="cart" startConnector="angle" endConnector="angle_out"/>',
         '<ssd:Connection startConnector="angle_out" endElement="cart" endConnector="angle"/>'),
        ('<ssd:Connection startConnector="free_in" endElement="cart" endConnector="disturb"/>',
         '<ssd:Connection startElement="cart" startConnector="disturb" endConnector="free_in"/>'),
    ]
    for a, b in swaps:
        assert a in s
        s = s.replace(a, b)
    return s


def test_connection_written_end_to_start_in_nested_systems(tmp_path: Path, fmu_dir: Path) -> None:
    """Was ``cart.push has two incoming connections``: read as it flows, the system equals
    the one written start to end."""
    forward = tmp_path / "forward.ssd"
    forward.write_text(NESTED.replace("{fmus}", str(fmu_dir)))
    backward = tmp_path / "backward.ssd"
    backward.write_text(_reversed(NESTED.replace("{fmus}", str(fmu_dir))))
    a, b = read_ssd(forward), read_ssd(backward)
    assert b.connections == a.connections
    (conn,) = b.connections
    assert (conn.source, conn.target, conn.factor) == ("gen.y[1]", "cart/plant.force", 0.002)


def test_connection_between_two_inputs_is_still_an_error(tmp_path: Path, fmu_dir: Path) -> None:
    """Turning a connection around needs its kinds to say so: two inputs fed by one link
    are reported, not guessed."""
    s = NESTED.replace("{fmus}", str(fmu_dir)).replace(
        '<ssd:Connection startConnector="disturb" endElement="plant" endConnector="disturbance"/>',
        '<ssd:Connection startConnector="disturb" endElement="plant" endConnector="disturbance"/>\n'
        '          <ssd:Connection startConnector="push" endElement="plant" endConnector="disturbance"/>')
    p = tmp_path / "twice.ssd"
    p.write_text(s)
    with pytest.raises(SystemStructureError, match=r"cart/plant.disturbance has two incoming connections"):
        read_ssd(p)


# ---------------------------------------------------------------- Binary
def test_binary_connection_is_refused_by_plan_and_run(tmp_path: Path, typed3_wide: Path, fmu_dir: Path,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    """``plan`` listed it and ``run`` silently transferred nothing."""
    shutil.copy(typed3_wide, tmp_path / "Wide.fmu")
    p = _ssd(tmp_path, """    <ssd:Elements>
      <ssd:Component name="a" source="Wide.fmu"/>
      <ssd:Component name="b" source="Wide.fmu"/>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="a" startConnector="blob" endElement="b" endConnector="blob_in"/>
    </ssd:Connections>""")
    message = ("system foreign: connection a.blob -> b.blob_in: Binary variables are not exchanged "
               "(connections of Binary and Clock variables are not supported)")
    system = read_ssd(p)
    with pytest.raises(SystemStructureError) as exc:
        explain_schedule(system, fmu_dir)
    assert str(exc.value) == message
    with pytest.raises(SystemStructureError, match="Binary variables are not exchanged"):
        _initialize(system, fmu_dir)
    build = str(fmu_dir.parent)
    assert _cli(capsys, "plan", str(p), "--build-dir", build) == (2, f"fuzzycosim: error: {message}")
    assert _cli(capsys, "run", str(p), "--build-dir", build, "--out", str(tmp_path / "r"),
                "--no-progress") == (2, f"fuzzycosim: error: {message}")


# ---------------------------------------------------------------- 64-bit integers
INT64_MAX, INT64_MIN, UINT64_MAX = 2**63 - 1, -(2**63), 2**64 - 1
ABOVE_2_53 = 2**53 + 1  # 9007199254740993: the nearest float is 2**53


def _wide_system(tmp_path: Path, typed3_wide: Path, big: str, ubig: str, in_file: bool) -> Path:
    """SSP 2.0: the Int64 and UInt64 parameters bound inline or by an .ssv file."""
    shutil.copy(typed3_wide, tmp_path / "Wide.fmu")
    pset = f"""<ssv:ParameterSet version="2.0" name="p"
        xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues">
                <ssv:Parameters>
                  <ssv:Parameter name="big"><ssv:Int64 value="{big}"/></ssv:Parameter>
                  <ssv:Parameter name="ubig"><ssv:UInt64 value="{ubig}"/></ssv:Parameter>
                </ssv:Parameters>
              </ssv:ParameterSet>"""
    if in_file:
        (tmp_path / "wide.ssv").write_text(f'<?xml version="1.0" encoding="UTF-8"?>\n{pset}\n')
        binding = '<ssd:ParameterBinding source="wide.ssv"/>'
    else:
        binding = f"<ssd:ParameterBinding><ssd:ParameterValues>{pset}</ssd:ParameterValues></ssd:ParameterBinding>"
    return _ssd(tmp_path, f"""    <ssd:Elements>
      <ssd:Component name="a" source="Wide.fmu">
        <ssd:ParameterBindings>{binding}</ssd:ParameterBindings>
      </ssd:Component>
    </ssd:Elements>""", version="2.0")


def _set_values(system_path: Path, fmu_dir: Path) -> tuple[int, int]:
    """The values of ``big`` and ``ubig`` as the FMU holds them after initialization."""
    ex = Execution(read_ssd(system_path), fmu_dir)
    try:
        ex.initialize()
        fmu = ex._comps["a"].inst._fmu  # fmpy's FMU3Slave: fmi3GetInt64/UInt64 as Python ints
        return fmu.getInt64([14])[0], fmu.getUInt64([15])[0]
    finally:
        ex.close()


@pytest.mark.parametrize("in_file", [False, True], ids=["inline", "ssv-file"])
@pytest.mark.parametrize(("big", "ubig"), [(ABOVE_2_53, ABOVE_2_53), (INT64_MAX, UINT64_MAX), (INT64_MIN, 0)])
def test_int64_and_uint64_parameters_are_exact(tmp_path: Path, typed3_wide: Path, fmu_dir: Path,
                                               big: int, ubig: int, in_file: bool) -> None:
    """9007199254740993 was set as ...992; the Int64 and UInt64 maxima were refused as out of
    range (read as floats, 2**63 and 2**64)."""
    p = _wide_system(tmp_path, typed3_wide, str(big), str(ubig), in_file)
    params = read_ssd(p).components["a"].parameters
    assert params == {"big": big, "ubig": ubig} and all(type(v) is int for v in params.values())
    assert _set_values(p, fmu_dir) == (big, ubig)


@pytest.mark.parametrize(("big", "ubig", "message"), [
    (INT64_MAX + 1, 0, f"a.big = {INT64_MAX + 1} is outside the FMI Int64 range"),
    (0, UINT64_MAX + 1, f"a.ubig = {UINT64_MAX + 1} is outside the FMI UInt64 range"),
    (0, -1, "a.ubig = -1 is outside the FMI UInt64 range"),
])
def test_int64_and_uint64_range_is_checked_exactly(tmp_path: Path, typed3_wide: Path, fmu_dir: Path,
                                                   big: int, ubig: int, message: str) -> None:
    p = _wide_system(tmp_path, typed3_wide, str(big), str(ubig), in_file=True)
    ex = Execution(read_ssd(p), fmu_dir)
    try:
        with pytest.raises(SystemStructureError, match=message.replace("[", r"\[")):
            ex.initialize()
    finally:
        ex.close()


def test_int64_parameter_of_a_system_file_is_exact(tmp_path: Path, typed3_wide: Path, fmu_dir: Path) -> None:
    """The same through a YAML system file (a YAML integer and a quoted one)."""
    shutil.copy(typed3_wide, tmp_path / "Wide.fmu")
    p = tmp_path / "wide.yaml"
    p.write_text(f"name: wide\nstop_time: 0.3\nstep_size: 0.1\ncomponents:\n  a:\n    fmu: Wide.fmu\n"
                 f"    parameters: {{big: {INT64_MAX}, ubig: '{ABOVE_2_53}'}}\n")
    system = load_system(p)
    assert system.components["a"].parameters == {"big": INT64_MAX, "ubig": ABOVE_2_53}
    ex = Execution(system, fmu_dir)
    try:
        ex.initialize()
        fmu = ex._comps["a"].inst._fmu
        assert (fmu.getInt64([14])[0], fmu.getUInt64([15])[0]) == (INT64_MAX, ABOVE_2_53)
    finally:
        ex.close()


# ---------------------------------------------------------------- base step, units, FMUs
def test_run_without_a_base_step_says_what_plan_says(tmp_path: Path, typed3: Path, fmu_dir: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    """``run`` said ``step size must be > 0, got 0.0``."""
    shutil.copy(typed3, tmp_path / "Typed3.fmu")
    p = _ssd(tmp_path, '    <ssd:Elements><ssd:Component name="a" source="Typed3.fmu"/></ssd:Elements>',
             experiment="")
    expected = "fuzzycosim: error: system foreign names no base step; give one (--step)"
    build = str(fmu_dir.parent)
    assert _cli(capsys, "plan", str(p), "--build-dir", build) == (2, expected)
    assert _cli(capsys, "run", str(p), "--build-dir", build, "--out", str(tmp_path / "r"),
                "--no-progress") == (2, expected)
    with pytest.raises(ConfigurationError, match="names no base step"):
        Execution(read_ssd(p), fmu_dir)
    assert Execution(read_ssd(p), fmu_dir, step_size=0.1).step_size == 0.1
    assert main(["run", str(p), "--build-dir", build, "--out", str(tmp_path / "r"), "--no-progress",
                 "--step", "0.1"]) == 0


def test_export_without_a_base_step_is_refused(tmp_path: Path, typed3: Path, fmu_dir: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    shutil.copy(typed3, tmp_path / "Typed3.fmu")
    p = _ssd(tmp_path, '    <ssd:Elements><ssd:Component name="a" source="Typed3.fmu"/></ssd:Elements>',
             experiment="")
    assert _cli(capsys, "export", str(p), "--build-dir", str(fmu_dir.parent), "--out", str(tmp_path / "o")) == (
        2, "fuzzycosim: error: system foreign names no base step; the exported loop steps at it (add one to the file)")


def test_run_json_unit_is_null_for_variables_without_one(tmp_path: Path, typed3: Path, fmu_dir: Path) -> None:
    """Was ``"1"`` for a Real without a unit (and ``""`` for the other types)."""
    shutil.copy(typed3, tmp_path / "Typed3.fmu")
    p = _ssd(tmp_path, '    <ssd:Elements><ssd:Component name="a" source="Typed3.fmu"/></ssd:Elements>')
    out = tmp_path / "r"
    assert main(["run", str(p), "--build-dir", str(fmu_dir.parent), "--out", str(out), "--no-progress"]) == 0
    columns = {c["name"]: c for c in json.loads((out / "run.json").read_text())["columns"]}
    assert columns["time"]["unit"] == "s"
    for name in ("a.y[1]", "a.clock", "a.count", "a.odd", "a.parity"):
        assert columns[name]["unit"] is None, name


def test_every_missing_fmu_is_named(tmp_path: Path, typed3: Path, fmu_dir: Path,
                                    capsys: pytest.CaptureFixture[str]) -> None:
    """Only the first one was named."""
    shutil.copy(typed3, tmp_path / "Typed3.fmu")
    p = _ssd(tmp_path, """    <ssd:Elements>
      <ssd:Component name="a" source="Gone1.fmu"/>
      <ssd:Component name="b" source="Typed3.fmu"/>
      <ssd:Component name="c" source="resources/Gone2.fmu"/>
    </ssd:Elements>""")
    expected = (f"system foreign: 2 FMUs do not exist: {tmp_path / 'Gone1.fmu'} (component a), "
                f"{tmp_path / 'resources' / 'Gone2.fmu'} (component c)")
    with pytest.raises(SystemStructureError) as exc:
        _initialize(read_ssd(p), fmu_dir)
    assert str(exc.value) == expected
    build = str(fmu_dir.parent)
    assert _cli(capsys, "plan", str(p), "--build-dir", build) == (2, f"fuzzycosim: error: {expected}")
