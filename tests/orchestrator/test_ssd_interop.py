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
