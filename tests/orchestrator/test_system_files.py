"""Strict, composable system files: unknown keys are errors with a hint, ``extends:``."""

from __future__ import annotations

from pathlib import Path

import pytest

from fuzzycosim.orchestrator.errors import SystemStructureError
from fuzzycosim.orchestrator.loader import load_system, systems_dir
from fuzzycosim.sweep import SweepError, load_sweep_spec

BASE = (systems_dir() / "pendulum-ffb.yaml").read_text()


@pytest.mark.parametrize("text, message", [
    (BASE.replace("stop_time:", "stop_tme:"), "unknown key 'stop_tme' (did you mean 'stop_time'?)"),
    (BASE.replace("record_decimation:", "decimaton:") if "record_decimation:" in BASE
     else BASE + "decimaton: 2\n", "unknown key 'decimaton'"),
    (BASE.replace("    parameters:", "    paramters:", 1), "unknown key 'paramters' (did you mean 'parameters'?)"),
])
def test_unknown_keys_are_errors_with_a_hint(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "typo.yaml"
    path.write_text(text)
    with pytest.raises(SystemStructureError, match=message.replace("(", r"\(").replace(")", r"\)").replace("?", r"\?")):
        load_system(path)


def test_extends_overrides_the_base(tmp_path: Path) -> None:
    """A short delta file: base from the bundled system, two values changed, the rest kept."""
    (tmp_path / "base.yaml").write_text(BASE)
    (tmp_path / "heavy.yaml").write_text(
        "extends: base\nname: pendulum-heavy\ncomponents:\n  plant:\n    parameters:\n      m: 0.2\nstop_time: 5.0\n")
    base, heavy = load_system(tmp_path / "base.yaml"), load_system(tmp_path / "heavy.yaml")
    assert heavy.name == "pendulum-heavy" and heavy.stop_time == 5.0
    assert heavy.components["plant"].parameters["m"] == 0.2
    assert {k: v for k, v in heavy.components["plant"].parameters.items() if k != "m"} == \
        {k: v for k, v in base.components["plant"].parameters.items() if k != "m"}
    assert [c.source for c in heavy.connections] == [c.source for c in base.connections]
    assert heavy.study.design == base.study.design


def test_extends_cycle_and_missing_base(tmp_path: Path) -> None:
    (tmp_path / "a.yaml").write_text("extends: b\n")
    (tmp_path / "b.yaml").write_text("extends: a\n")
    with pytest.raises(SystemStructureError, match="deeper than"):
        load_system(tmp_path / "a.yaml")
    (tmp_path / "c.yaml").write_text("extends: nowhere\nname: c\n")
    with pytest.raises(SystemStructureError, match="extends 'nowhere'"):
        load_system(tmp_path / "c.yaml")


def test_sweep_specification_shares_the_loader(tmp_path: Path) -> None:
    path = tmp_path / "spec.yaml"
    path.write_text("systems: [pendulum-ffb]\nparms:\n  plant.m: 0.1:0.2:2\n")
    with pytest.raises(SweepError, match=r"unknown key 'parms' \(did you mean 'params'\?\)"):
        load_sweep_spec(path)


def test_car_systems_are_deltas_of_one_base() -> None:
    """The ten car systems extend systems/bases/car.yaml and state only what differs; the
    connections they state replace the base's connection to the same input."""
    cars = sorted(systems_dir().glob("car-*.yaml"))
    assert len(cars) >= 8
    for path in cars:
        lines = path.read_text().splitlines()
        assert lines[0] == "extends: bases/car" and len(lines) <= 60, path.name
    noekf = load_system("car-fuzzy-noekf")
    feed = {c.target: c.source for c in noekf.connections}
    assert feed["kinematic.q[1]"] == "sensors.dr_pose[1]"
    assert len(noekf.connections) == len(load_system("car-fuzzy-ekf").connections)


@pytest.mark.parametrize("file", ["../evil.png", "/tmp/evil.png", "sub/x.png", ".hidden.png", "..", "C:x.png"])
def test_plot_file_must_be_a_plain_file_name(tmp_path: Path, file: str) -> None:
    path = tmp_path / "evil.yaml"
    path.write_text(BASE + f"  - file: {file!r}\n    title: x\n    panels: []\n")
    with pytest.raises(SystemStructureError, match="must be a plain file name"):
        load_system(path)


def test_a_hostile_system_name_stays_inside_its_folders(tmp_path: Path, fmu_dir: Path,
                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    """name: ../../escaped cannot lead the run folder, the design record or the packed .ssp
    out of their folders."""
    from fuzzycosim.app import pack_systems, run_study
    from fuzzycosim.orchestrator.structure import safe_name

    assert safe_name("../../x") == "_.._x" and "/" not in safe_name("/etc/passwd")
    path = tmp_path / "hostile.yaml"
    path.write_text(BASE.replace("name: pendulum-ffb", "name: ../../escaped"))
    ws = tmp_path / "ws"
    ws.mkdir()
    monkeypatch.chdir(ws)
    build = fmu_dir.parent
    result = run_study(path, stop=0.01, progress=False, build_dir=build)
    assert result.out_dir.resolve().parent == (ws / "runs").resolve()
    record = build / "design" / "_.._escaped.json"
    (ssp,) = pack_systems(build, [str(path)])
    try:
        assert record.exists() and ssp.parent == build / "systems"
    finally:
        record.unlink(missing_ok=True)
        ssp.unlink(missing_ok=True)
    assert not (tmp_path.parent / "escaped").exists() and not (build.parent / "escaped.json").exists()
