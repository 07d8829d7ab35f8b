"""SSD files as other tools write them: graphical elements, file: URIs, remote sources,
files without a base step (plan)."""

from __future__ import annotations

from pathlib import Path

import pytest
from ssd_samples import GOOD_SSD

from fuzzycosim.cli import main
from fuzzycosim.orchestrator.errors import ConfigurationError, SystemStructureError
from fuzzycosim.orchestrator.plan import explain_schedule
from fuzzycosim.orchestrator.ssp import read_ssd


def _ssd(tmp_path: Path, fmu_dir: Path, edit=lambda s: s) -> Path:  # noqa: ANN001
    p = tmp_path / "SystemStructure.ssd"
    p.write_text(edit(GOOD_SSD.replace("{fmus}", str(fmu_dir)).replace("{extra_connection}", "")))
    return p


def _geometry(s: str) -> str:
    """What a graphical editor adds: system and element geometry, connector and connection
    geometry, graphical notes."""
    s = s.replace('</ssd:Connectors>\n        <ssd:ParameterBindings>',
                  '</ssd:Connectors>\n        <ssd:ElementGeometry x1="10" y1="10" x2="30" y2="30"/>\n'
                  '        <ssd:ParameterBindings>', 1)
    s = s.replace('<ssd:Connector name="angle" kind="output"><ssc:Real unit="rad"/></ssd:Connector>',
                  '<ssd:Connector name="angle" kind="output"><ssc:Real unit="rad"/>'
                  '<ssd:ConnectorGeometry x="1" y="0.5"/></ssd:Connector>')
    s = s.replace('endConnector="force"/>',
                  'endConnector="force"><ssd:ConnectionGeometry pointsX="20 40" pointsY="20 20"/>'
                  '</ssd:Connection>')
    s = s.replace("</ssd:Connections>", '</ssd:Connections>\n    <ssd:SystemGeometry x1="0" y1="0" x2="100" y2="100"/>'
                  '<ssd:GraphicalElements><ssd:Note x1="0" y1="0" x2="5" y2="5" text="a note"/>'
                  '</ssd:GraphicalElements>')
    return s


def test_graphical_elements_are_ignored(tmp_path: Path, fmu_dir: Path) -> None:
    plain = read_ssd(_ssd(tmp_path, fmu_dir))
    drawn = read_ssd(_ssd(tmp_path, fmu_dir, _geometry))
    assert "ConnectionGeometry" in (tmp_path / "SystemStructure.ssd").read_text()
    assert drawn.to_dict() == plain.to_dict()


def test_file_uri_source(tmp_path: Path, fmu_dir: Path) -> None:
    p = _ssd(tmp_path, fmu_dir, lambda s: s.replace(f'source="{fmu_dir}/InvertedPendulum.fmu"',
                                                    f'source="{(fmu_dir / "InvertedPendulum.fmu").as_uri()}"'))
    system = read_ssd(p)
    assert Path(system.components["plant"].fmu) == fmu_dir / "InvertedPendulum.fmu"


def test_remote_source_is_a_clear_error(tmp_path: Path, fmu_dir: Path) -> None:
    p = _ssd(tmp_path, fmu_dir, lambda s: s.replace(f'source="{fmu_dir}/InvertedPendulum.fmu"',
                                                    'source="proxyfmu://localhost?file=InvertedPendulum.fmu"'))
    with pytest.raises(SystemStructureError, match="proxyfmu: sources are not supported"):
        read_ssd(p)


def test_plan_without_a_base_step(tmp_path: Path, fmu_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    p = _ssd(tmp_path, fmu_dir, lambda s: s.replace('<osp:FixedStepAlgorithm baseStepSize="0.001"/>',
                                                    '<osp:FixedStepAlgorithm baseStepSize="0.001"/>')
             .replace("<ssd:Annotations>", "<ssd:Annotations><!-- -->", 1))
    text = p.read_text()
    a = text.index("<ssd:Annotations><!-- -->")
    b = text.index("</ssd:Annotations>", a) + len("</ssd:Annotations>")
    p.write_text(text[:a] + text[b:])  # the default experiment without its algorithm annotation
    system = read_ssd(p)
    assert system.step_size == 0.0
    with pytest.raises(ConfigurationError, match="names no base step"):
        explain_schedule(system, fmu_dir)
    assert "base step 0.002 s" in explain_schedule(system, fmu_dir, step_size=0.002)
    rc = main(["plan", str(p), "--build-dir", str(fmu_dir.parent)])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and err == f"fuzzycosim: error: system {system.name} names no base step; give one (--step)"


NESTED = """<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription name="nested" version="1.0"
    xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"
    xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations">
  <ssd:System name="root">
    <ssd:Connectors>
      <ssd:Connector name="angle_out" kind="output"><ssc:Real unit="rad"/></ssd:Connector>
      <ssd:Connector name="free_in" kind="input"><ssc:Real unit="rad/s2"/></ssd:Connector>
    </ssd:Connectors>
    <ssd:ParameterBindings>
      <ssd:ParameterBinding>
        <ssd:ParameterValues>
          <ssv:ParameterSet version="1.0" name="top">
            <ssv:Parameters>
              <ssv:Parameter name="gen.amplitude[1]"><ssv:Real value="0.5"/></ssv:Parameter>
            </ssv:Parameters>
          </ssv:ParameterSet>
        </ssd:ParameterValues>
      </ssd:ParameterBinding>
    </ssd:ParameterBindings>
    <ssd:Elements>
      <ssd:Component name="gen" source="{fmus}/ReferenceGenerator.fmu">
        <ssd:Connectors>
          <ssd:Connector name="y[1]" kind="output"><ssc:Real unit="kN"/></ssd:Connector>
        </ssd:Connectors>
      </ssd:Component>
      <ssd:System name="cart">
        <ssd:Connectors>
          <ssd:Connector name="push" kind="input"><ssc:Real unit="kN"/></ssd:Connector>
          <ssd:Connector name="disturb" kind="input"><ssc:Real unit="rad/s2"/></ssd:Connector>
          <ssd:Connector name="angle" kind="output"><ssc:Real unit="rad"/></ssd:Connector>
        </ssd:Connectors>
        <ssd:ParameterBindings>
          <ssd:ParameterBinding>
            <ssd:ParameterValues>
              <ssv:ParameterSet version="1.0" name="cart">
                <ssv:Parameters>
                  <ssv:Parameter name="plant.angle0"><ssv:Real value="0.03"/></ssv:Parameter>
                </ssv:Parameters>
              </ssv:ParameterSet>
            </ssd:ParameterValues>
          </ssd:ParameterBinding>
        </ssd:ParameterBindings>
        <ssd:Elements>
          <ssd:Component name="plant" source="{fmus}/InvertedPendulum.fmu">
            <ssd:Connectors>
              <ssd:Connector name="angle" kind="output"><ssc:Real unit="rad"/></ssd:Connector>
              <ssd:Connector name="force" kind="input"><ssc:Real unit="N"/></ssd:Connector>
              <ssd:Connector name="disturbance" kind="input"><ssc:Real unit="rad/s2"/></ssd:Connector>
            </ssd:Connectors>
          </ssd:Component>
        </ssd:Elements>
        <ssd:Connections>
          <ssd:Connection startConnector="push" endElement="plant" endConnector="force"/>
          <ssd:Connection startConnector="disturb" endElement="plant" endConnector="disturbance"/>
          <ssd:Connection startElement="plant" startConnector="angle" endConnector="angle"/>
        </ssd:Connections>
      </ssd:System>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="gen" startConnector="y[1]" endElement="cart" endConnector="push">
        <ssc:LinearTransformation factor="0.002"/>
      </ssd:Connection>
      <ssd:Connection startConnector="free_in" endElement="cart" endConnector="disturb"/>
      <ssd:Connection startElement="cart" startConnector="angle" endConnector="angle_out"/>
    </ssd:Connections>
  </ssd:System>
  <ssd:Units>
    <ssc:Unit name="N"><ssc:BaseUnit kg="1" m="1" s="-2"/></ssc:Unit>
    <ssc:Unit name="kN"><ssc:BaseUnit kg="1" m="1" s="-2" factor="1000"/></ssc:Unit>
    <ssc:Unit name="rad"><ssc:BaseUnit rad="1"/></ssc:Unit>
    <ssc:Unit name="rad/s2"><ssc:BaseUnit rad="1" s="-2"/></ssc:Unit>
  </ssd:Units>
  <ssd:DefaultExperiment startTime="0" stopTime="0.01">
    <ssd:Annotations>
      <ssc:Annotation type="com.opensimulationplatform">
        <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="0.001"/></osp:Algorithm>
      </ssc:Annotation>
    </ssd:Annotations>
  </ssd:DefaultExperiment>
</ssd:SystemStructureDescription>
"""


def test_nested_systems_with_connectors_and_bindings_are_flattened(tmp_path: Path, fmu_dir: Path) -> None:
    """A subsystem with its own connectors and parameter binding (as OMSimulator writes
    them): its component becomes ``cart/plant``; the connection through the subsystem's
    connector keeps its transformation; a root input nobody feeds leaves the input at its
    start value; system-level bindings reach the components."""
    from fuzzycosim.orchestrator.execution import Execution
    from fuzzycosim.orchestrator.observer import Recorder

    p = tmp_path / "nested.ssd"
    p.write_text(NESTED.replace("{fmus}", str(fmu_dir)))
    system = read_ssd(p)
    assert list(system.components) == ["gen", "cart/plant"]
    assert system.components["cart/plant"].parameters == {"angle0": 0.03}
    assert system.components["gen"].parameters == {"amplitude[1]": 0.5}
    (conn,) = system.connections
    assert (conn.source, conn.target, conn.factor, conn.offset) == ("gen.y[1]", "cart/plant.force", 0.002, 0.0)
    ex = Execution(system, fmu_dir)
    rec = Recorder(["cart/plant.angle"])
    ex.add_observer(rec)
    ex.run()
    assert rec.series("cart/plant.angle")[0] == 0.03 and ex.step_index == 10
