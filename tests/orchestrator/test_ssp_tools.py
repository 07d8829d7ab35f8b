"""SSP files as libcosim and OMSimulator write them (``ssp_fixtures/``), run with foreign
FMUs (the C test FMU ``Typed`` and the pendulum): the libcosim-style system gives the same
trajectories in libcosim and in our orchestrator; the OMSimulator-style system (nested
system, system connectors, system-level bindings, prefix, parameter mapping, geometry)
equals the same system written as YAML; the SSP 2.0 form of a file reads as its 1.0 form."""

from __future__ import annotations

import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest

from fuzzycosim.orchestrator.errors import SystemStructureError
from fuzzycosim.orchestrator.execution import Execution
from fuzzycosim.orchestrator.loader import load_system
from fuzzycosim.orchestrator.observer import Recorder
from fuzzycosim.orchestrator.ssp import read_ssd, read_ssp

HERE = Path(__file__).resolve().parent
FIXTURES = HERE / "ssp_fixtures"
pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc is not installed")


def _tree(name: str, tmp_path: Path, typed: Path, fmu_dir: Path, edit=None) -> Path:  # noqa: ANN001
    """A fixture folder copied with its FMUs in ``resources/`` (``edit`` rewrites its XML files)."""
    root = tmp_path / name
    shutil.copytree(FIXTURES / name, root)
    shutil.copy(typed, root / "resources" / "Typed.fmu")
    shutil.copy(fmu_dir / "InvertedPendulum.fmu", root / "resources" / "InvertedPendulum.fmu")
    if edit is not None:
        for f in [*root.glob("*.ssd"), *root.glob("resources/*.ss?")]:
            f.write_text(edit(f.read_text()))
    return root


def _pack(root: Path) -> Path:
    ssp = root.with_suffix(".ssp")
    with zipfile.ZipFile(ssp, "w") as zf:
        for f in sorted(root.rglob("*")):
            if f.is_file():
                zf.write(f, f.relative_to(root).as_posix())
    return ssp


def _run(system, fmu_dir: Path, record: list[str], **kw) -> Recorder:  # noqa: ANN001
    ex = Execution(system, fmu_dir, **kw)
    rec = Recorder(record)
    ex.add_observer(rec)
    ex.run()
    return rec


SIGNALS = ["counter.count", "counter.odd", "counter.y", "follower.count", "follower.y", "plant.angle"]


def test_libcosim_style_typed_system_equals_libcosim(typed: Path, tmp_path: Path, fmu_dir: Path) -> None:
    """Integer, Boolean and Real connections (one with a linear transformation), inline and
    file parameter sets: our Jacobi run and libcosim's agree at every step (0.5 s), the
    Integer, Boolean and Real outputs of the C FMU exactly."""
    pytest.importorskip("libcosimpy")
    from benchmarks.libcosim_run import run_libcosim

    ssp = _pack(_tree("libcosim_typed", tmp_path, typed, fmu_dir))
    system = read_ssp(ssp, tmp_path / "x")
    assert system.components["follower"].parameters == {"gain": 2.0, "stop_at": 0.0}
    ours = _run(system, fmu_dir, SIGNALS, algorithm="jacobi")
    theirs = run_libcosim(ssp, 0.5, SIGNALS)
    assert theirs["time"].shape == (50,)
    np.testing.assert_allclose(ours.time[1:], theirs["time"], rtol=0, atol=1e-12)
    for sig in SIGNALS[:-1]:  # the counters: exactly equal
        np.testing.assert_array_equal(ours.series(sig)[1:], theirs[sig], err_msg=sig)
    # the pendulum agrees to a few ulp (1.1e-16 rad also without the transformation: the
    # plant model, not the connection, differs in its last bit between the two masters)
    np.testing.assert_allclose(ours.series("plant.angle")[1:], theirs["plant.angle"], rtol=1e-14, atol=0)
    assert ours.series("follower.count")[-1] > 0 and ours.series("plant.angle")[-1] != ours.series("plant.angle")[0]


def test_ssp2_file_reads_as_its_ssp1_form(typed: Path, tmp_path: Path, fmu_dir: Path) -> None:
    """Version 2.0 with FMI 3.0 type names (Float64, Int32) in connectors and parameter sets:
    the same system as the 1.0 file, and the same run."""
    def to_v2(text: str) -> str:
        declaration, _, text = text.partition("\n")  # the XML declaration stays 1.0
        for old, new in (('version="1.0"', 'version="2.0"'), ("ssc:Real", "ssc:Float64"),
                         ("ssc:Integer", "ssc:Int32"), ("ssv:Real", "ssv:Float64"), ("ssv:Integer", "ssv:Int32")):
            text = text.replace(old, new)
        return declaration + "\n" + text

    v1 = read_ssd(_tree("libcosim_typed", tmp_path / "1", typed, fmu_dir) / "SystemStructure.ssd")
    v2_root = _tree("libcosim_typed", tmp_path / "2", typed, fmu_dir, to_v2)
    assert 'version="2.0"' in (v2_root / "SystemStructure.ssd").read_text()
    assert "ssv:Int32" in (v2_root / "resources" / "follower.ssv").read_text()
    v2 = read_ssd(v2_root / "SystemStructure.ssd")
    d1, d2 = v1.to_dict(), v2.to_dict()
    for d in (d1, d2):
        for c in d["components"].values():
            c["fmu"] = Path(c["fmu"]).name
    assert d1 == d2
    a, b = _run(v1, fmu_dir, SIGNALS), _run(v2, fmu_dir, SIGNALS)
    np.testing.assert_array_equal(a.data, b.data)
    # what SSP 2.0 adds without a 1.0 meaning is named in one line
    ssd = v2_root / "SystemStructure.ssd"
    ssd.write_text(ssd.read_text().replace('<ssd:Connector name="y" kind="output"><ssc:Float64/>',
                                           '<ssd:Connector name="y" kind="output"><ssc:Binary/>', 1))
    with pytest.raises(SystemStructureError, match=r"line \d+: type Binary \(SSP 2.0\) is not supported"):
        read_ssd(ssd)
    ssd.write_text(ssd.read_text().replace('version="2.0"', 'version="3.0"', 1))
    with pytest.raises(SystemStructureError, match="SSP version '3.0' is not supported"):
        read_ssd(ssd)


YAML_EQUIVALENT = """name: counting
stop_time: 1.0
step_size: 0.1
algorithm: jacobi
components:
  counter:
    fmu: {typed}
    parameters: {{gain: 0.5, label: from the ssv, mode: up, stop_at: 0, enable: true}}
  sub/follower:
    fmu: {typed}
    parameters: {{gain: 2, label: deep}}
connections:
  - [counter.count, sub/follower.increment]
  - [counter.odd, sub/follower.enable]
"""


def test_omsimulator_style_system_equals_its_yaml_form(typed: Path, tmp_path: Path, fmu_dir: Path,
                                                       caplog: pytest.LogCaptureFixture) -> None:
    """OMSimulator's layout: the nested system's component becomes ``sub/follower``; the
    connections run through the subsystem's connectors; the base step is the fixed-step
    master's; the root's bindings take precedence over the subsystem's and the component's
    (gain 2, not 5 or 7), reach the follower through two parameter connectors, and the
    counter's ``.ssv`` goes through its prefix and mapping (linear, Enumeration, Integer and
    Boolean transformations); a name that matches nothing is ignored with a warning."""
    root = _tree("omsimulator", tmp_path, typed, fmu_dir)
    with caplog.at_level("WARNING"):
        system = read_ssp(_pack(root), tmp_path / "x")
    assert [r.getMessage() for r in caplog.records] == [
        "SystemStructure.ssd: 1 parameter binding(s) of system root name no variable and are ignored: "
        "sub.nothing_here"]
    assert list(system.components) == ["sub/follower", "counter"]
    assert system.step_size == 0.1 and (system.start_time, system.stop_time) == (0.0, 1.0)
    assert system.components["counter"].parameters == {
        "gain": 0.5, "label": "from the ssv", "mode": "up", "stop_at": 0.0, "enable": 1.0}
    assert system.components["sub/follower"].parameters == {"gain": 2.0, "label": "deep"}
    assert sorted((c.source, c.target) for c in system.connections) == [
        ("counter.count", "sub/follower.increment"), ("counter.odd", "sub/follower.enable")]
    (tmp_path / "eq.yaml").write_text(YAML_EQUIVALENT.format(typed=typed))
    record = ["counter.count", "counter.y", "sub/follower.count", "sub/follower.y"]
    ssp_run = _run(system, fmu_dir, record)
    yaml_run = _run(load_system(tmp_path / "eq.yaml"), fmu_dir, record)
    for name in record:
        np.testing.assert_array_equal(ssp_run.series(name), yaml_run.series(name), err_msg=name)
    assert ssp_run.series("sub/follower.y")[-1] == 2.0 * ssp_run.series("sub/follower.count")[-1] > 0


@pytest.mark.parametrize("edit, message", [
    (lambda s: s.replace('<ssc:MapEntry source="99" target="0" />', '<ssc:MapEntry source="98" target="0" />'),
     r"counter.ssm line \d+: mapping of counter.limit: value 99 has no MapEntry in its IntegerMappingTransformation"),
    (lambda s: s.replace('<ssd:ParameterMapping source="resources/counter.ssm" />',
                         '<ssd:ParameterMapping source="resources/missing.ssm" />'),
     "parameter mapping missing.ssm does not exist"),
    (lambda s: s.replace('<ssd:ParameterMapping source="resources/counter.ssm" />',
                         '<ssd:ParameterMapping source="resources/counter.ssm" sourceBase="component" />'),
     r"sourceBase='component' \(a file inside the component\) is not supported"),
    (lambda s: s.replace('target="counter.gain">\n\t\t<ssc:LinearTransformation',
                         'target="counter.gain">\n\t\t<ssc:LinearTransformation scale="2"'),
     "does not conform to SystemStructureParameterMapping.xsd"),
])
def test_mapping_errors_are_one_line(typed: Path, tmp_path: Path, fmu_dir: Path, edit, message: str) -> None:  # noqa: ANN001
    root = _tree("omsimulator", tmp_path, typed, fmu_dir, edit)
    with pytest.raises(SystemStructureError, match=message) as info:
        read_ssd(root / "SystemStructure.ssd")
    assert "\n" not in str(info.value)


def test_inline_mapping_and_prefix_on_a_component(typed: Path, tmp_path: Path, fmu_dir: Path) -> None:
    """An inline ``ssm:ParameterMapping`` on a component's binding, after its prefix."""
    ssd = _tree("libcosim_typed", tmp_path, typed, fmu_dir) / "SystemStructure.ssd"
    text = ssd.read_text().replace(
        '<ssd:ParameterBinding source="resources/follower.ssv"/>',
        '<ssd:ParameterBinding source="resources/follower.ssv" prefix="my_">'
        '<ssd:ParameterMapping><ssm:ParameterMapping version="1.0">'
        '<ssm:MappingEntry source="my_gain" target="gain"><ssc:LinearTransformation factor="3" offset="1"/>'
        '</ssm:MappingEntry></ssm:ParameterMapping></ssd:ParameterMapping></ssd:ParameterBinding>').replace(
        'xmlns:osp=', 'xmlns:ssm="http://ssp-standard.org/SSP1/SystemStructureParameterMapping"\n    xmlns:osp=')
    ssd.write_text(text)
    system = read_ssd(ssd)
    assert system.components["follower"].parameters == {"gain": 7.0, "my_stop_at": 0.0}
