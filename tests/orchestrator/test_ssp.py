"""SSP 1.0 both ways, cross-tool identity with libcosim, and bad SSD input."""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pytest
from lxml import etree
from ssd_samples import GOOD_SSD

from benchmarks.libcosim_run import run_libcosim
from fuzzycosim.app import pack_systems
from fuzzycosim.orchestrator.errors import AlgebraicLoopError, FMUError, SystemStructureError
from fuzzycosim.orchestrator.execution import Execution
from fuzzycosim.orchestrator.loader import available_systems, load_system
from fuzzycosim.orchestrator.observer import Recorder
from fuzzycosim.orchestrator.plan import schedule_of
from fuzzycosim.orchestrator.scenario import ScenarioRunner, load_scenario
from fuzzycosim.orchestrator.ssp import read_ssd, read_ssp, safe_extract, validate_xml

ROOT = Path(__file__).resolve().parents[2]
SIGNALS = ["plant.angle", "plant.angular_velocity", "controller.u[1]", "reference.y[1]"]


@pytest.fixture(scope="module")
def ssps(fmu_dir: Path) -> dict[str, Path]:
    """Every scenario packed as an .ssp by the build (with its designed gains)."""
    paths = pack_systems(fmu_dir.parent)
    return {p.stem: p for p in paths}


def test_every_scenario_has_a_schema_valid_ssp(ssps: dict[str, Path], tmp_path: Path) -> None:
    assert set(ssps) == set(available_systems())
    for name, path in ssps.items():
        with zipfile.ZipFile(path) as zf:
            names = zf.namelist()
            assert "SystemStructure.ssd" in names
            root = etree.fromstring(zf.read("SystemStructure.ssd"))
            validate_xml(root, "SystemStructureDescription.xsd", name)
            for n in names:
                if n.endswith(".ssv"):
                    validate_xml(etree.fromstring(zf.read(n)), "SystemStructureParameterValues.xsd", n)
            assert any(n.endswith(".fmu") for n in names)


@pytest.mark.parametrize("name", ["pendulum-ffb", "pendulum-fb"])
def test_ssp_round_trip(name: str, ssps: dict[str, Path], tmp_path: Path) -> None:
    """Reading back what we wrote gives the same components, connections and parameters."""
    original = load_system(name)
    back = read_ssp(ssps[name], tmp_path / "x")
    assert list(back.components) == list(original.components)
    assert [(c.source, c.target, c.factor, c.offset) for c in back.connections] == [
        (c.source, c.target, c.factor, c.offset) for c in original.connections
    ]
    for comp, orig in original.components.items():
        for k, v in orig.parameters.items():
            assert back.components[comp].parameters[k] == v
    assert "K[1,1]" in back.components["controller"].parameters  # the designed gain travels
    assert back.step_size == original.step_size and back.stop_time == original.stop_time
    assert back.study.algorithm == original.study.algorithm
    assert [m.name for m in back.study.metrics] == [m.name for m in original.study.metrics]


def test_ssp_run_equals_yaml_run(ssps: dict[str, Path], fmu_dir: Path) -> None:
    """The packed .ssp and the YAML scenario (plus its design) give identical trajectories."""
    from fuzzycosim.app import design_overrides, ensure_design

    yaml_sys = load_system("pendulum-ffb")
    overrides = design_overrides(ensure_design(yaml_sys, fmu_dir.parent))
    runs = []
    for system, ov in ((yaml_sys, overrides), (load_system(ssps["pendulum-ffb"]), {})):
        ex = Execution(system, fmu_dir, stop_time=1.0, parameter_overrides=ov)
        r = Recorder(SIGNALS)
        ex.add_observer(r)
        ex.run()
        runs.append(r.data)
    np.testing.assert_array_equal(runs[0], runs[1])


@pytest.fixture(scope="module")
def libcosim_run(ssps: dict[str, Path]) -> dict[str, np.ndarray]:
    return run_libcosim(ssps["pendulum-ffb"], 2.0, SIGNALS)


def _ours(ssp: Path, fmu_dir: Path, algorithm: str, stop: float = 2.0,
          scenario: Path | None = None) -> Recorder:
    ex = Execution(load_system(ssp), fmu_dir, stop_time=stop, algorithm=algorithm)
    r = Recorder(SIGNALS)
    ex.add_observer(r)
    if scenario is not None:
        ex.add_manipulator(ScenarioRunner(load_scenario(scenario)))
    ex.run()
    return r


@pytest.mark.slow
def test_libcosim_matches_our_jacobi(libcosim_run: dict, ssps: dict[str, Path], fmu_dir: Path) -> None:
    """Same .ssp, same step: libcosim and our Jacobi agree to 1e-9 on every signal (2 s)."""
    ours = _ours(ssps["pendulum-ffb"], fmu_dir, "jacobi")
    assert libcosim_run["time"].shape == (2000,)
    for sig in SIGNALS:
        d = np.max(np.abs(ours.series(sig)[1:] - libcosim_run[sig]))
        assert d <= 1e-9, (sig, d)


@pytest.mark.slow
def test_gauss_seidel_differs_by_one_step_on_feedthrough_connections(
    libcosim_run: dict, ssps: dict[str, Path], fmu_dir: Path
) -> None:
    """Gauss-Seidel removes the one-step delay of libcosim's (Jacobi) schedule on the
    connections into the controller (plant and reference outputs, which feed through to
    u); the controller-to-plant connection is a zero-order hold in both."""
    system = load_system(ssps["pendulum-ffb"])
    gs_schedule = schedule_of(system, fmu_dir, "gauss-seidel")
    assert gs_schedule.order == ("plant", "reference", "disturbance", "controller")
    gs = {(t.source, t.target): t.reads_current for t in gs_schedule.timing(system.connections)}
    jac = {(t.source, t.target): t.reads_current
           for t in schedule_of(system, fmu_dir, "jacobi").timing(system.connections)}
    assert gs[("plant.angle", "controller.x[1]")] and gs[("reference.y[1]", "controller.xd[1]")]
    assert not gs[("controller.u[1]", "plant.force")]
    assert not any(jac.values())
    ours = _ours(ssps["pendulum-ffb"], fmu_dir, "gauss-seidel")
    d = np.max(np.abs(ours.series("controller.u[1]")[1:] - libcosim_run["controller.u[1]"]))
    assert d > 1e-4  # measured 1.2e-2 N: the delay matters for the control signal
    # the reference is an open-loop source: identical in both schedules
    assert np.max(np.abs(ours.series("reference.y[1]")[1:] - libcosim_run["reference.y[1]"])) < 1e-15


@pytest.mark.slow
def test_scenario_file_runs_identically_in_libcosim(ssps: dict[str, Path], fmu_dir: Path,
                                                    tmp_path: Path) -> None:
    """A bias on a connected input, an override on a feedthrough input and resets."""
    sc = tmp_path / "events.yaml"
    sc.write_text(
        "events:\n"
        "  - {time: 0.5, model: plant, variable: disturbance, action: bias, value: 2.0}\n"
        "  - {time: 1.2, model: plant, variable: disturbance, action: reset}\n"
        "  - {time: 0.8, model: controller, variable: 'x[1]', action: override, value: 0.01}\n"
        "  - {time: 1.0, model: controller, variable: 'x[1]', action: reset}\n"
    )
    lc = run_libcosim(ssps["pendulum-ffb"], 2.0, SIGNALS, scenario=sc)
    ours = _ours(ssps["pendulum-ffb"], fmu_dir, "jacobi", scenario=sc)
    for sig in SIGNALS:
        assert np.max(np.abs(ours.series(sig)[1:] - lc[sig])) <= 1e-9, sig


def test_step_disturbance_scenario(fmu_dir: Path) -> None:
    """The step disturbance of systems/scenarios changes nothing before 5 s and moves the
    angle after it; the reset at 12 s removes the bias."""
    path = ROOT / "systems" / "scenarios" / "pendulum-step-disturbance.yaml"
    base = _ours(Path("pendulum-ffb"), fmu_dir, "gauss-seidel", stop=8.0)
    step = _ours(Path("pendulum-ffb"), fmu_dir, "gauss-seidel", stop=8.0, scenario=path)
    t = base.time
    before = t <= 5.0
    np.testing.assert_array_equal(base.series("plant.angle")[before], step.series("plant.angle")[before])
    after = t >= 5.5
    assert np.max(np.abs(base.series("plant.angle")[after] - step.series("plant.angle")[after])) > 1e-3


# ---------------------------------------------------------------------- bad input


def _ssd(tmp_path: Path, fmu_dir: Path, text: str | None = None, **subs: str) -> Path:
    body = (text or GOOD_SSD).replace("{fmus}", str(fmu_dir)).replace(
        "{extra_connection}", subs.get("extra_connection", "")
    )
    p = tmp_path / "SystemStructure.ssd"
    p.write_text(body)
    return p


def test_foreign_ssd_inline_parameters_and_unit_conversion(tmp_path: Path, fmu_dir: Path) -> None:
    """A hand-written SSD (inline ParameterValues, kN -> N unit conversion) reads and runs."""
    system = read_ssd(_ssd(tmp_path, fmu_dir))
    assert system.components["plant"].parameters == {"angle0": 0.02, "n_substeps": 2.0}
    (conn,) = system.connections
    assert conn.factor == pytest.approx(1000.0) and conn.offset == 0.0
    ex = Execution(system, fmu_dir, parameter_overrides={"gen.amplitude[1]": 0.001})
    r = Recorder(["plant.angle", "gen.y[1]"])
    ex.add_observer(r)
    ex.run()
    assert r.time[-1] == pytest.approx(0.01)
    # suppressUnitConversion: the kN value passes as it is
    text = (tmp_path / "SystemStructure.ssd").read_text().replace(
        'endConnector="force"/>', 'endConnector="force" suppressUnitConversion="true"/>')
    (tmp_path / "SystemStructure.ssd").write_text(text)
    (conn,) = read_ssd(tmp_path / "SystemStructure.ssd").connections
    assert (conn.factor, conn.offset, conn.explicit) == (1.0, 0.0, True)


@pytest.mark.parametrize(
    ("mutation", "message"),
    [
        (lambda s: s.replace("<ssd:Units>", "<ssd:SignalDictionaries/><ssd:Units>"),
         "SignalDictionaries"),
        (lambda s: s.replace('endConnector="force"', 'endConnector="torque"'), "no connector 'torque'"),
        (lambda s: s.replace('<ssc:Real unit="kN"/>', "<ssc:Boolean/>"), "mismatched types"),
        (lambda s: s.replace('m="1" s="-2" factor="1000"', 'm="1" s="-1" factor="1000"'),
         "different dimensions"),
        (lambda s: s.replace("</ssd:System>", "<ssd:Elements/></ssd:System>"), "conform"),
        (lambda s: s.replace("<ssd:Connections>", "<ssd:Connections"), "malformed XML"),
        (lambda s: s.replace('startElement="gen"', 'startElement="ghost"'), "unknown component 'ghost'"),
    ],
)
def test_bad_ssd_is_one_clear_error(tmp_path: Path, fmu_dir: Path, mutation, message: str) -> None:
    path = _ssd(tmp_path, fmu_dir, mutation(GOOD_SSD))
    with pytest.raises(SystemStructureError) as info:
        read_ssd(path)
    text = str(info.value)
    assert message in text, text
    assert "\n" not in text or "line" in text


def test_unsupported_element_names_element_and_line(tmp_path: Path, fmu_dir: Path) -> None:
    dictionary = '<ssd:SignalDictionaryReference name="signals" dictionary="bus"/>\n      '
    text = GOOD_SSD.replace('<ssd:Component name="gen"', dictionary + '<ssd:Component name="gen"')
    with pytest.raises(SystemStructureError, match=r"line \d+: signal dictionary references are not supported"):
        read_ssd(_ssd(tmp_path, fmu_dir, text))


def test_binding_to_unknown_variable_is_ignored_with_a_warning(tmp_path: Path, fmu_dir: Path,
                                                               caplog: pytest.LogCaptureFixture) -> None:
    """SSP: names of a parameter binding that match no variable of the FMU are ignored; the
    reader says so once, naming them (a system file of this project keeps them an error)."""
    text = GOOD_SSD.replace('name="angle0"', 'name="angle_zero"')
    system = read_ssd(_ssd(tmp_path, fmu_dir, text))
    with caplog.at_level("WARNING"):
        Execution(system, fmu_dir).run()
    assert [r.getMessage() for r in caplog.records if "angle_zero" in r.getMessage()] == [
        "system foreign: plant has no variable angle_zero; its parameter binding value is ignored"]
    system.components["plant"].strict = True
    with pytest.raises(SystemStructureError, match="angle_zero"):
        Execution(system, fmu_dir).run()


def test_algebraic_loop_through_ssd(tmp_path: Path, fmu_dir: Path) -> None:
    """Two controllers feeding each other through direct-feedthrough inputs: a cycle."""
    text = f"""<?xml version="1.0"?>
<ssd:SystemStructureDescription name="loop" version="1.0"
    xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon">
  <ssd:System name="loop"><ssd:Elements>
    <ssd:Component name="a" source="{fmu_dir}/FFBController.fmu"/>
    <ssd:Component name="b" source="{fmu_dir}/FFBController.fmu"/>
  </ssd:Elements><ssd:Connections>
    <ssd:Connection startElement="a" startConnector="u[1]" endElement="b" endConnector="x[1]"/>
    <ssd:Connection startElement="b" startConnector="u[1]" endElement="a" endConnector="x[1]"/>
  </ssd:Connections></ssd:System>
</ssd:SystemStructureDescription>"""
    p = tmp_path / "loop.ssd"
    p.write_text(text)
    system = read_ssd(p)
    with pytest.raises(AlgebraicLoopError) as info:
        Execution(system, fmu_dir, step_size=1e-3, stop_time=0.01).run()
    assert {"a.u[1]", "b.x[1]", "b.u[1]", "a.x[1]"} <= set(info.value.variables)


def _crafted_zip(path: Path, entry: str) -> None:
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("SystemStructure.ssd", "<x/>")
        zf.writestr(entry, "owned")


@pytest.mark.parametrize("entry", ["../evil.txt", "/tmp/evil_abs.txt", "resources/../../evil.txt"])
def test_archive_entries_outside_target_are_refused(tmp_path: Path, entry: str) -> None:
    archive = tmp_path / "crafted.ssp"
    _crafted_zip(archive, entry)
    target = tmp_path / "out" / "inner"
    with pytest.raises(SystemStructureError, match="refusing archive entry"):
        safe_extract(archive, target)
    assert not (tmp_path / "out" / "evil.txt").exists()
    assert not (tmp_path / "evil.txt").exists()
    assert not list(target.glob("*")) if target.exists() else True


def test_fmu_error_mid_run_names_instance_function_time(fmu_dir: Path, tmp_path: Path) -> None:
    """A plant leaving its region mid-run: FMUError with instance, function, status, time, log."""
    system = load_system("pendulum-ffb")
    ex = Execution(system, fmu_dir, stop_time=5.0,
                   parameter_overrides={"disturbance.amplitude[1]": 200.0})
    rec = Recorder(["plant.angle"], csv_path=tmp_path / "results.csv")
    ex.add_observer(rec)
    with pytest.raises(FMUError) as info:
        ex.run()
    err = info.value
    assert err.instance == "plant" and err.function == "fmi2DoStep" and err.status == 2
    assert err.time is not None and 0 < err.time < 5.0
    assert any("left its region" in line for line in err.log)
    rows = (tmp_path / "results.csv").read_text().splitlines()
    assert len(rows) > 10 and rows[0].startswith("time,")


def test_initialization_loop_solved_iteratively(tmp_path: Path, fmu_dir: Path) -> None:
    """With a tolerance, an algebraic loop through initial unknowns is solved by fixed-point
    iteration (loop gain 1e-3 * K * Lam < 1 converges), and the run breaks it with one step
    of delay; without a tolerance the same system is an AlgebraicLoopError with a hint."""
    text = f"""<?xml version="1.0"?>
<ssd:SystemStructureDescription name="loop" version="1.0"
    xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon">
  <ssd:System name="loop"><ssd:Elements>
    <ssd:Component name="a" source="{fmu_dir}/FFBController.fmu"/>
    <ssd:Component name="b" source="{fmu_dir}/FFBController.fmu"/>
  </ssd:Elements><ssd:Connections>
    <ssd:Connection startElement="a" startConnector="u[1]" endElement="b" endConnector="x[1]">
      <ssc:LinearTransformation factor="0.001" offset="0.01"/></ssd:Connection>
    <ssd:Connection startElement="b" startConnector="u[1]" endElement="a" endConnector="x[1]">
      <ssc:LinearTransformation factor="0.001" offset="0.02"/></ssd:Connection>
  </ssd:Connections></ssd:System>
</ssd:SystemStructureDescription>"""
    p = tmp_path / "loop.ssd"
    p.write_text(text)
    system = read_ssd(p)
    with pytest.raises(AlgebraicLoopError, match="init-tolerance"):
        Execution(system, fmu_dir, step_size=1e-3, stop_time=0.01).run()
    ex = Execution(system, fmu_dir, step_size=1e-3, stop_time=0.01, init_tolerance=1e-12)
    ex.initialize()
    ua, ub = ex.get("a.u[1]"), ex.get("b.u[1]")
    xa, xb = 0.001 * ub + 0.02, 0.001 * ua + 0.01
    # the fixed point: each controller's error e = xd - x = -x matches the input computed
    # from the other controller's output through the transformation
    assert abs(ex.get("a.e[1]") + xa) < 1e-12 and abs(ex.get("b.e[1]") + xb) < 1e-12
    assert 2 <= ex.init_iterations < 20
    assert ua != 0.0
    ex.step_until(0.01)
    ex.close()


FMPY_SSP = """
import sys
import numpy as np
from fmpy.ssp.simulation import simulate_ssp
from fmpy.ssp.ssd import Parameter, ParameterSet
from fuzzycosim.orchestrator.loader import load_system
ssp = sys.argv[1]
system = load_system(ssp)
ps = ParameterSet(name="all")
for cname, c in system.components.items():
    for k, v in c.parameters.items():
        p = Parameter(name=f"{cname}.{k}")
        p.type, p.value = "Real", v
        ps.parameters.append(p)
r = simulate_ssp(ssp, stop_time=1.0, step_size=0.001, parameter_set=ps)
np.save(sys.argv[2], np.stack([r["time"], r["plant.angle"], r["controller.u[1]"]], axis=1))
"""


@pytest.mark.slow
def test_fmpy_ssp_runner_agrees_with_our_jacobi(ssps: dict[str, Path], fmu_dir: Path,
                                                 tmp_path: Path) -> None:
    """fmpy's own SSP runner (fmpy.ssp.simulation.simulate_ssp) on the same .ssp.

    It ignores components' ParameterBindings (parameters must be passed as one parameter
    set with ``component.variable`` names) and labels the outputs after each step with
    the step's start time; with both accounted for it matches our Jacobi schedule.
    """
    import subprocess
    import sys

    out = tmp_path / "fmpy.npy"
    proc = subprocess.run([sys.executable, "-c", FMPY_SSP, str(ssps["pendulum-ffb"]), str(out)],
                          capture_output=True, text=True, timeout=300, cwd=str(ROOT), check=False)
    assert proc.returncode == 0, proc.stderr[-2000:]
    theirs = np.load(out)
    ours = _ours(ssps["pendulum-ffb"], fmu_dir, "jacobi", stop=1.0)
    n = min(len(theirs), len(ours.time)) - 1
    for j, sig in ((1, "plant.angle"), (2, "controller.u[1]")):
        d = np.max(np.abs(ours.series(sig)[1:n + 1] - theirs[:n, j]))
        assert d <= 1e-9, (sig, d)


def test_crafted_fmu_is_refused(tmp_path: Path) -> None:
    """An .fmu whose archive would write outside its folder is refused before extraction."""
    from fuzzycosim.orchestrator.fmu import load_image

    fmu = tmp_path / "Evil.fmu"
    with zipfile.ZipFile(ROOT / "build" / "fmus" / "InvertedPendulum.fmu") as src, \
            zipfile.ZipFile(fmu, "w") as dst:
        for info in src.infolist():
            dst.writestr(info, src.read(info))
        dst.writestr("../../escaped.txt", "owned")
    with pytest.raises(SystemStructureError, match="refusing archive entry"):
        load_image(fmu)
    assert not (tmp_path.parent / "escaped.txt").exists()


def test_plan_explains_delays(capsys: pytest.CaptureFixture, fmu_dir: Path) -> None:
    """`fuzzycosim plan`: order, same-step vs previous-step per connection, decimation."""
    from fuzzycosim.cli import main

    assert main(["plan", "pendulum-ffb"]) == 0
    gs = capsys.readouterr().out
    assert "1. plant" in gs and "4. controller" in gs
    line = next(l for l in gs.splitlines() if l.strip().startswith("plant.angle -> controller.x[1]"))
    assert "same step" in line
    line = next(l for l in gs.splitlines() if l.strip().startswith("controller.u[1] -> plant.force"))
    assert "zero-order hold" in line
    assert main(["plan", "pendulum-ffb", "--algorithm", "jacobi"]) == 0
    jac = capsys.readouterr().out
    line = next(l for l in jac.splitlines() if l.strip().startswith("plant.angle -> controller.x[1]"))
    assert "ONE STEP OF DELAY" in line
    assert "in parallel" in jac


def test_whole_system_state_round_trip(fmu_dir: Path) -> None:
    """save, run N steps, restore, run N steps again: bit-identical, twice from one state."""
    ex = Execution(load_system("pendulum-ffb"), fmu_dir, stop_time=2.0)
    ex.initialize()
    ex.step_until(0.5)
    saved = ex.save_state()
    runs = []
    for _ in range(3):
        rows = []
        for _ in range(300):
            ex.step()
            rows.append(ex.values.copy())
        runs.append(np.array(rows))
        ex.restore_state(saved)
        assert ex.time == 0.5
    np.testing.assert_array_equal(runs[0], runs[1])
    np.testing.assert_array_equal(runs[0], runs[2])
    ex.free_state(saved)
    ex.close()


def test_realtime_pacing(tmp_path: Path, fmu_dir: Path) -> None:
    """--realtime 0.5 on 0.2 s of simulated time takes at least 0.4 s of wall time."""
    from fuzzycosim.app import run_system

    info = run_system("pendulum-ffb", out_dir=tmp_path, stop=0.2, progress=False, realtime=0.5)
    assert info["realtime_achieved"] <= 0.5 * 1.02
    assert info["wall_time_s"] >= 0.4


def test_libcosim_in_this_process_on_every_system(ssps: dict[str, Path], fmu_dir: Path) -> None:
    """libcosim runs every paper system in the orchestrator's own process, twice in a row,
    after our Jacobi run of the same .ssp (same FMUs loaded in both): 10 base steps, the two
    libcosim runs identical, and on the seed 001 / seed 000 arm systems and coop-robots every
    connected output equal to ours to 1e-9 (coop-robots: 7e-18 measured, its plant's initial
    forces depending on no input set at initialization). (The car's 1 ms kinematic controller
    under a 0.1 ms base step is sampled on libcosim's own multirate schedule.)"""
    for name, ssp in sorted(ssps.items()):
        system = load_system(ssp)
        signals = sorted({c.source for c in system.connections})
        period = int(np.lcm.reduce([c.decimation for c in system.components.values()]))
        stop = max(10, period) * system.step_size  # every component steps at least once
        ex = Execution(system, fmu_dir, stop_time=stop, algorithm="jacobi")
        rec = Recorder(signals)
        ex.add_observer(rec)
        ex.run()
        first = run_libcosim(ssp, stop, signals)
        second = run_libcosim(ssp, stop, signals)
        for sig in signals:
            np.testing.assert_array_equal(first[sig], second[sig], err_msg=f"{name} {sig}")
            assert np.all(np.isfinite(first[sig]))
            if not name.startswith(("pendulum", "twolink", "coop")):
                continue
            d = np.max(np.abs(rec.series(sig)[1:] - first[sig]))
            assert d < 1e-9, f"{name}: {sig} differs from libcosim by {d:g}"
