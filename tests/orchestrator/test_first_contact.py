"""What a newcomer meets first: bundled files by name, ``show`` / ``list``, consistent options,
did-you-mean errors, said defaults (unconnected inputs, metrics without a value), progress
messages and the figures' legends."""

from __future__ import annotations

import json
import logging
import sys
import types
from pathlib import Path

import numpy as np
import pytest
import yaml

from fuzzycosim.app import AppError, RunResult, announce_kernel_compilation
from fuzzycosim.cli import _parser, main
from fuzzycosim.orchestrator.errors import SystemStructureError
from fuzzycosim.orchestrator.loader import bundled_files, load_system, resolve_bundled, systems_dir
from fuzzycosim.orchestrator.observer import ProgressObserver
from fuzzycosim.orchestrator.structure import evaluate_number
from fuzzycosim.sweep import NOT_AVAILABLE, summarize

ROOT = Path(__file__).resolve().parents[2]


def run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    rc = main(argv)
    out, err = capsys.readouterr()
    return rc, out, err


def one_error_line(rc: int, err: str) -> str:
    assert rc != 0
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("fuzzycosim: error:"), err
    return lines[0]


# ---------------------------------------------------------------------- bundled files
def test_extends_names_a_bundled_system(tmp_path: Path) -> None:
    (tmp_path / "mine.yaml").write_text("name: mine\nextends: pendulum-ffb\nstop_time: 2.0\n", encoding="utf-8")
    mine, base = load_system(tmp_path / "mine.yaml"), load_system("pendulum-ffb")
    assert mine.name == "mine" and mine.stop_time == 2.0
    assert list(mine.components) == list(base.components)
    assert mine.components["controller"].parameters == base.components["controller"].parameters


def test_extends_unknown_name_suggests(tmp_path: Path) -> None:
    (tmp_path / "mine.yaml").write_text("name: mine\nextends: pendulum-fbb\n", encoding="utf-8")
    with pytest.raises(SystemStructureError, match=r"did you mean pendulum-fb"):
        load_system(tmp_path / "mine.yaml")


def test_show_prints_the_bundled_file_and_a_copy_loads(capsys: pytest.CaptureFixture[str], tmp_path: Path,
                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    rc, out, _ = run(["show", "car-fuzzy-ekf"], capsys)
    assert rc == 0
    assert out == (systems_dir() / "car-fuzzy-ekf.yaml").read_text(encoding="utf-8")
    # the copy lives elsewhere: its "extends: bases/car" resolves to the bundled base
    monkeypatch.chdir(tmp_path)
    (tmp_path / "my-car.yaml").write_text(out, encoding="utf-8")
    copy = load_system(tmp_path / "my-car.yaml")
    assert list(copy.components) == list(load_system("car-fuzzy-ekf").components)
    rc, out, _ = run(["show", "arm-robustness"], capsys)
    assert rc == 0 and out == (systems_dir() / "sweeps" / "arm-robustness.yaml").read_text(encoding="utf-8")


def test_show_unknown_name(capsys: pytest.CaptureFixture[str]) -> None:
    line = one_error_line(*run(["show", "pendulm-ffb"], capsys)[::2])
    assert "did you mean pendulum-ffb" in line and "list --files" in line


def test_list_shows_whole_descriptions_components_and_files(capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, _ = run(["list"], capsys)
    assert rc == 0
    longest = max((load_system(n) for n in bundled_files("system")), key=lambda s: len(s.description))
    assert len(" ".join(longest.description.split())) > 110
    assert " ".join(longest.description.split()) in out
    assert "components: plant (InvertedPendulum), reference (ReferenceGenerator)" in out
    assert f"file: {systems_dir() / 'pendulum-ffb.yaml'}" in out


def test_list_files_names_every_bundled_file(capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, _ = run(["list", "--files"], capsys)
    assert rc == 0
    for kind in ("system", "base", "scenario", "sweep"):
        for name, path in bundled_files(kind).items():
            assert f"{name:26s} {path}" in out
            assert path.is_file()
    assert "show pendulum-ffb > my-system.yaml" in out


def test_scenario_and_sweep_by_name_from_any_folder(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.chdir(tmp_path)
    assert resolve_bundled("pendulum-step-disturbance", "scenario") == \
        systems_dir() / "scenarios" / "pendulum-step-disturbance.yaml"
    # the checkout paths of older examples also resolve
    assert resolve_bundled("systems/sweeps/arm-robustness.yaml", "sweep") == systems_dir() / "sweeps" / \
        "arm-robustness.yaml"
    with pytest.raises(SystemStructureError, match=r"unknown scenario 'pendulum-step' .*bundled: "):
        resolve_bundled("pendulum-step", "scenario")
    (tmp_path / "mine.yaml").write_text("events: []\n", encoding="utf-8")
    assert resolve_bundled("mine.yaml", "scenario") == Path("mine.yaml")


def test_sweep_positional_names_a_bundled_spec(capsys: pytest.CaptureFixture[str], tmp_path: Path,
                                               monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)  # not the checkout: the spec comes from package data
    line = one_error_line(*run(["sweep", "arm-robustness", "--max-runs", "5", "--out", str(tmp_path / "o")],
                               capsys)[::2])
    # the bundled specification was read (and refused before any build, as too large for --max-runs)
    assert f"{systems_dir() / 'sweeps' / 'arm-robustness.yaml'}: samples = 100 is outside [1, 5]" in line


def test_help_texts_use_no_checkout_paths(capsys: pytest.CaptureFixture[str]) -> None:
    commands = ["build", "design", "run", "plan", "export", "crosscheck", "table", "sweep", "list", "show"]
    for cmd in commands:
        with pytest.raises(SystemExit):
            main([cmd, "--help"])
        out = capsys.readouterr().out
        assert "systems/" not in out, cmd
        assert "scenario names" not in out and "the scenario's PNG" not in out, cmd


# ---------------------------------------------------------------------- option consistency
def test_global_options_after_the_command() -> None:
    p = _parser()
    a = p.parse_args(["run", "pendulum-ffb", "-v", "--workspace", "/tmp/w"])
    assert a.verbose and a.workspace == "/tmp/w"
    b = p.parse_args(["--workspace", "/tmp/w", "--debug", "run", "pendulum-ffb"])  # not reset by the command
    assert b.workspace == "/tmp/w" and b.debug and not b.verbose


def test_build_dir_everywhere_and_old_spellings() -> None:
    p = _parser()
    assert p.parse_args(["build", "--build-dir", "/tmp/b"]).build_dir == "/tmp/b"
    assert p.parse_args(["build", "--out", "/tmp/b"]).build_dir == "/tmp/b"
    ex = p.parse_args(["export", "pendulum-ffb", "--expose", "plant.*", "--output", "controller.u[1]"])
    assert ex.expose == ["plant.*", "controller.u[1]"]
    with pytest.raises(SystemExit):
        p.parse_args(["build", "--help"])


def test_old_spellings_are_hidden(capsys: pytest.CaptureFixture[str]) -> None:
    for argv, hidden in ((["build", "--help"], "--out"), (["export", "--help"], "--output")):
        with pytest.raises(SystemExit):
            main(argv)
        assert hidden + " " not in capsys.readouterr().out


# ---------------------------------------------------------------------- errors that help
def test_set_unknown_variable_lists_them(capsys: pytest.CaptureFixture[str], tmp_path: Path, fmu_dir: Path) -> None:
    base = ["run", "pendulum-ffb", "--stop", "0.01", "--no-progress", "--out", str(tmp_path),
            "--build-dir", str(fmu_dir.parent)]
    line = one_error_line(*run([*base, "--set", "plant.mass=1"], capsys)[::2])
    assert "FMU InvertedPendulum (component plant) has no variable 'mass'" in line
    assert "its parameters and inputs: mc, m, l, g," in line
    line = one_error_line(*run([*base, "--set", "plant.mc_=1"], capsys)[::2])
    assert "(did you mean mc?)" in line
    line = one_error_line(*run([*base, "--set", "plnt.m=1"], capsys)[::2])
    assert "no component 'plnt' (did you mean plant?)" in line
    assert not (tmp_path / "run.json").exists()  # refused before the run started


def test_unknown_system_suggests(capsys: pytest.CaptureFixture[str]) -> None:
    line = one_error_line(*run(["plan", "pendulum-fbb"], capsys)[::2])
    assert "unknown system 'pendulum-fbb' (did you mean pendulum-fb" in line


def test_not_a_number_is_said_plainly() -> None:
    with pytest.raises(SystemStructureError) as info:
        evaluate_number("abc", "--set plant.m")
    assert "Name(" not in str(info.value) and "ctx=" not in str(info.value)
    assert str(info.value).startswith("--set plant.m: 'abc' is not a number (expected e.g. 0.5")
    with pytest.raises(SystemStructureError, match="divides by zero"):
        evaluate_number("1/0", "x")
    assert evaluate_number("pi/2", "x") == pytest.approx(np.pi / 2)


def test_misspelled_fmu_name(capsys: pytest.CaptureFixture[str], tmp_path: Path, fmu_dir: Path) -> None:
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump({"name": "s", "stop_time": 0.01, "step_size": 0.001,
                                    "components": {"plant": {"fmu": "InvertedPendulm"}}}), encoding="utf-8")
    line = one_error_line(*run(["plan", str(path), "--build-dir", str(fmu_dir.parent)], capsys)[::2])
    assert "unknown FMU 'InvertedPendulm' (component plant) (did you mean InvertedPendulum?)" in line
    assert "fuzzycosim build" not in line


# ---------------------------------------------------------------------- said defaults
def test_plan_lists_unconnected_inputs(capsys: pytest.CaptureFixture[str], fmu_dir: Path) -> None:
    rc, out, err = run(["plan", "car-fuzzy-ekf", "--build-dir", str(fmu_dir.parent)], capsys)
    assert rc == 0, err
    section = out.split("Unconnected inputs")[1].split("\n\n")[0]
    assert "plant.slip  = 0.0  (FMU default)" in section
    rc, out, _ = run(["plan", "pendulum-ffb", "--build-dir", str(fmu_dir.parent)], capsys)
    assert rc == 0 and "Unconnected inputs" not in out


def test_run_warns_about_and_records_unconnected_inputs(capsys: pytest.CaptureFixture[str], tmp_path: Path,
                                                         fmu_dir: Path, caplog: pytest.LogCaptureFixture) -> None:
    data = yaml.safe_load((systems_dir() / "pendulum-ffb.yaml").read_text(encoding="utf-8"))
    data.update(name="loose-pendulum", connections=[c for c in data["connections"]
                                                    if "disturbance" not in str(c)])
    for key in ("design", "plots", "metrics"):
        data.pop(key, None)
    data["components"].pop("disturbance")
    data["record"] = ["plant.*"]
    path = tmp_path / "loose.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    with caplog.at_level(logging.WARNING, logger="fuzzycosim"):
        rc, _, err = run(["run", str(path), "--stop", "0.01", "--no-progress", "--out", str(tmp_path / "o"),
                          "--build-dir", str(fmu_dir.parent)], capsys)
    assert rc == 0, err
    warned = [r.getMessage() for r in caplog.records if "connected to nothing" in r.getMessage()]
    assert warned == ["loose-pendulum: 1 input is connected to nothing, held at the FMU's start value: "
                      "plant.disturbance = 0.0"]
    info = json.loads((tmp_path / "o" / "run.json").read_text())
    assert info["unconnected_inputs"] == {"plant.disturbance": {"start": "0.0", "from": "FMU default"}}


def test_sweep_summary_keeps_a_metric_without_value() -> None:
    rows = [{"system": "s", "status": "ok", "late": None, "early": 1.0},
            {"system": "s", "status": "ok", "late": None, "early": 3.0},
            {"system": "s", "status": "failed", "late": None, "early": None}]
    summary = summarize(rows, ["late", "early"])
    assert summary["s"]["late"] == {"n": 0, "note": NOT_AVAILABLE}
    assert summary["s"]["early"]["n"] == 2 and summary["s"]["early"]["median"] == 2.0
    # the words of run's metric lines (from compute_metrics' note)
    from fuzzycosim.orchestrator.metrics import compute_metrics
    from fuzzycosim.orchestrator.structure import MetricSpec

    t = np.linspace(0.0, 1.0, 11)
    late = MetricSpec(name="late", kind="rms", variable="y", start=5.0, end=6.0)
    note = compute_metrics([late], {"time": t, "y": t})["late"]["note"]
    assert NOT_AVAILABLE == f"n/a ({note})"


# ---------------------------------------------------------------------- progress
class _View:
    n_steps = 1000
    period = 10
    step_index = 0


def test_progress_bar_opens_after_one_period() -> None:
    said = []
    bar = ProgressObserver("x", before_steps=lambda: said.append("compiling"))
    view = _View()
    bar.start(view)  # type: ignore[arg-type]
    assert said == ["compiling"] and bar._bar is None
    assert bar.next_step(0) == 10  # woken when every component has stepped once
    bar.observe(0, 5, view)  # type: ignore[arg-type]
    assert bar._bar is None
    bar.observe(0, 10, view)  # type: ignore[arg-type]
    assert bar._bar is not None and bar._bar.n == 10 and bar._bar.initial == 10
    view.step_index = 1000
    bar.finish(view, None)  # type: ignore[arg-type]
    off = ProgressObserver("x", enabled=False, before_steps=lambda: said.append("again"))
    off.start(view)  # type: ignore[arg-type]
    assert said == ["compiling"] and off.next_step(0) == 2**62


def test_kernel_compilation_is_announced(monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture) -> None:
    fake = types.ModuleType("fcs_fake_0000.controllers.jit")
    fake.uncached = lambda: 4  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "fcs_fake_0000.controllers.jit", fake)
    with caplog.at_level(logging.INFO, logger="fuzzycosim.progress"):
        count = announce_kernel_compilation("pendulum-ffb")
    assert count >= 1
    said = [r.getMessage() for r in caplog.records]
    assert f"pendulum-ffb: compiling model kernels (first run only, about {10 * count} s)" in said


def test_build_says_each_fmu_as_it_is_built(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    from fuzzycosim.fmus.builder import build_all

    seen = []
    with caplog.at_level(logging.INFO, logger="fuzzycosim.progress"):
        build_all(tmp_path, only=["ReferenceGenerator"])
        first = [r.getMessage() for r in caplog.records]
        caplog.clear()
        build_all(tmp_path, only=["ReferenceGenerator"], on_result=lambda r: seen.append((r.name, r.rebuilt)))
        assert not caplog.records  # up to date: nothing said
        build_all(tmp_path, only=["ReferenceGenerator"], force=True,
                  on_result=lambda r: seen.append((r.name, r.rebuilt)))
    assert first[0] == f"building 1 FMU (FMI 2.0) into {tmp_path}"
    assert first[1].startswith("  built ReferenceGenerator ")
    assert [r.getMessage() for r in caplog.records] == [first[0]]  # the caller reports each FMU itself
    assert seen == [("ReferenceGenerator", False), ("ReferenceGenerator", True)]


# ---------------------------------------------------------------------- Python API
def _result(tmp_path: Path) -> RunResult:
    t = np.linspace(0.0, 1.0, 11)
    return RunResult("s", t, {"plant.angle": np.sin(t)}, {"plant.angle": "rad"}, {}, "ok", {}, tmp_path)


def test_to_pandas_names_the_extra(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "pandas", None)  # as if not installed
    with pytest.raises(AppError, match=r"pip install 'fuzzycosim\[pandas\]'"):
        _result(tmp_path).to_pandas()
    extras = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    assert 'pandas = ["pandas>=' in extras


def test_plot_saves_to_a_file(tmp_path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    ax = _result(tmp_path).plot(file=tmp_path / "angle.png")
    assert (tmp_path / "angle.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert ax.get_legend().get_texts()[0].get_text() == "plant.angle [rad]"


# ---------------------------------------------------------------------- figures
def test_comparison_legends_one_form_four_digits_and_difference(tmp_path: Path,
                                                                monkeypatch: pytest.MonkeyPatch) -> None:
    import matplotlib.pyplot as plt

    from fuzzycosim.orchestrator.plots import plot_run
    from fuzzycosim.orchestrator.structure import PlotSpec

    kept = []
    monkeypatch.setattr(plt, "close", lambda fig=None: kept.append(fig))
    t = np.linspace(0.0, 20.0, 2001)
    ffb = {"time": t, "controller.e[1]": 0.0012344 * np.ones_like(t)}
    fb = {"time": t, "controller.e[1]": 0.0012399 * np.ones_like(t)}  # 3 digits would hide the difference
    spec = PlotSpec("cmp.png", "cmp", [{"rms_window": [10.0, 20.0], "series": [{"var": "controller.e[1]",
                                                                               "label": "FFB"}]}],
                    compare_with="pendulum-fb")
    path = PlotSpec("path.png", "path", [{"aspect": "equal", "series": [{"var": "y", "x": "x"}]}])
    plot_run([spec, path], {**ffb, "x": 10 * t, "y": t}, tmp_path, "pendulum-ffb", {"pendulum-fb": fb})
    texts = [x.get_text() for x in kept[0].axes[0].get_legend().get_texts()]
    assert texts == ["pendulum-ffb: e[1] (RMS over [10, 20] s: 0.001234)",
                     "pendulum-fb: e[1] (RMS over [10, 20] s: 0.00124, +0.45 % vs pendulum-ffb)"]
    assert kept[1].axes[0].get_aspect() == 1.0
    assert all(p.exists() for p in (tmp_path / "cmp.png", tmp_path / "path.png"))


def test_readme_names_bundled_files_not_checkout_paths() -> None:
    import re

    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert "systems/sweeps/" not in text and "systems/scenarios/" not in text
    sweeps = re.findall(r"fuzzycosim sweep ([a-z][\w-]+) ", text)
    assert {"arm-robustness", "car-noise"} <= set(sweeps)
    for name in sweeps:
        assert name in bundled_files("sweep") or name in bundled_files("system"), name
    for name in re.findall(r"--scenario ([a-z][\w-]+)", text):
        assert name in bundled_files("scenario"), name


def test_crosscheck_says_what_it_does(tmp_path: Path, fmu_dir: Path, caplog: pytest.LogCaptureFixture) -> None:
    import shutil

    from fuzzycosim.orchestrator.crosscheck import write_crosscheck

    one = tmp_path / "fmus"
    one.mkdir()
    shutil.copy2(fmu_dir / "ReferenceGenerator.fmu", one)
    with caplog.at_level(logging.INFO, logger="fuzzycosim.progress"):
        reports = write_crosscheck(one, tmp_path / "xc")
    said = [r.getMessage() for r in caplog.records]
    assert said[0].startswith("cross-check (FMI 2.0): a ") and "of each of 1 FMUs" in said[0]
    assert said[1].startswith("  [ 1/1] ReferenceGenerator") and said[1].endswith("ok")
    assert reports[0]["problems"] == []


def test_an_unconnected_input_the_file_sets_is_recorded_not_warned(capsys: pytest.CaptureFixture[str],
                                                                   tmp_path: Path, fmu_dir: Path,
                                                                   caplog: pytest.LogCaptureFixture) -> None:
    """An input the system file gives a value on purpose is no silent default: run.json
    records it, the run does not warn."""
    data = yaml.safe_load((systems_dir() / "pendulum-ffb.yaml").read_text(encoding="utf-8"))
    data.update(name="set-pendulum", connections=[c for c in data["connections"] if "disturbance" not in str(c)])
    for key in ("design", "plots", "metrics"):
        data.pop(key, None)
    data["components"].pop("disturbance")
    data["components"]["plant"].setdefault("parameters", {})["disturbance"] = 0.25
    data["record"] = ["plant.*"]
    path = tmp_path / "set.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    with caplog.at_level(logging.WARNING, logger="fuzzycosim"):
        rc, _, err = run(["run", str(path), "--stop", "0.01", "--no-progress", "--out", str(tmp_path / "o"),
                          "--build-dir", str(fmu_dir.parent)], capsys)
    assert rc == 0, err
    assert not [r for r in caplog.records if "connected to nothing" in r.getMessage()]
    info = json.loads((tmp_path / "o" / "run.json").read_text())
    assert info["unconnected_inputs"] == {"plant.disturbance": {"start": "0.25", "from": "system file"}}
