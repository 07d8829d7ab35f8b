"""The ``fuzzycosim`` command line, called in-process (``orchestrator.cli.main``)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest
import yaml

from fuzzycosim.cli import main
from fuzzycosim.orchestrator.loader import systems_dir

FMU_NAMES = ["FBController", "FFBController", "InvertedPendulum", "ReferenceGenerator"]

def run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    rc = main(argv)
    out, err = capsys.readouterr()
    return rc, out, err


def assert_one_line_error(rc: int, err: str) -> str:
    """Non-zero status and exactly one ``fuzzycosim: error:`` line; return it."""
    assert rc != 0
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("fuzzycosim: error:"), err
    return lines[0]


def short_run(tmp_path: Path, *extra: str, system: str = "pendulum-ffb") -> list[str]:
    return ["run", system, "--stop", "0.05", "--no-progress", "--out", str(tmp_path), *extra]


def write_yaml(tmp_path: Path, data: dict, name: str = "system.yaml") -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


def short_pendulum_yaml(tmp_path: Path) -> Path:
    """pendulum-ffb without design or plots, its metrics windowed inside [0, 0.05] s."""
    data = yaml.safe_load((systems_dir() / "pendulum-ffb.yaml").read_text(encoding="utf-8"))
    data["name"] = "tmp-pendulum-ffb"
    data.pop("design", None)
    data.pop("plots", None)
    data["metrics"]["rms_position_error"].update({"start": 0.0, "end": 0.05})
    return write_yaml(tmp_path, data)


# ---------------------------------------------------------------------- argument errors
def test_unknown_system(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    rc, _, err = run(short_run(tmp_path, system="no-such-system"), capsys)
    line = assert_one_line_error(rc, err)
    assert "no-such-system" in line


@pytest.mark.parametrize("step", ["0", "-1"])
def test_non_positive_step(capsys: pytest.CaptureFixture[str], tmp_path: Path, step: str) -> None:
    rc, _, err = run(short_run(tmp_path, "--step", step), capsys)
    line = assert_one_line_error(rc, err)
    assert "--step" in line


def test_step_not_dividing_stop(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    rc, _, err = run(short_run(tmp_path, "--step", "0.003"), capsys)
    line = assert_one_line_error(rc, err)
    assert "multiple" in line


def test_set_nan_parameter(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    rc, _, err = run(short_run(tmp_path, "--set", "controller.gamma_f=nan"), capsys)
    line = assert_one_line_error(rc, err)
    assert "controller.gamma_f" in line


def test_set_malformed(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    rc, _, err = run(short_run(tmp_path, "--set", "gamma_f"), capsys)
    line = assert_one_line_error(rc, err)
    assert "INSTANCE.VARIABLE=VALUE" in line


def test_set_invalid_plant_parameter_fails(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    rc, _, err = run(short_run(tmp_path, "--set", "plant.m=-1"), capsys)
    assert rc != 0
    assert "Traceback" not in err
    assert err.startswith("fuzzycosim: error:")
    assert "plant" in err
    assert "fmi2ExitInitializationMode" in err
    info = json.loads((tmp_path / "run.json").read_text())
    assert info["status"] == "failed"


def test_set_invalid_plant_parameter_names_it(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    rc, _, err = run(short_run(tmp_path, "--set", "plant.m=-1"), capsys)
    line = assert_one_line_error(rc, err)
    assert "parameter m" in line


def test_invalid_parameter_single_component_one_line(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    path = write_yaml(tmp_path, {
        "name": "plant-only", "stop_time": 0.01, "step_size": 0.001,
        "components": {"plant": {"fmu": "InvertedPendulum", "parameters": {"m": -1.0}}},
    })
    rc, _, err = run(["run", str(path), "--no-progress", "--out", str(tmp_path / "o")], capsys)
    line = assert_one_line_error(rc, err)
    assert "parameter m" in line


def test_missing_fmu(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    path = write_yaml(tmp_path, {
        "name": "missing", "stop_time": 0.01, "step_size": 0.001,
        "components": {"thing": {"fmu": "DoesNotExist"}},
    })
    rc, _, err = run(["run", str(path), "--no-progress", "--out", str(tmp_path / "o")], capsys)
    line = assert_one_line_error(rc, err)
    assert "DoesNotExist" in line


# ---------------------------------------------------------------------- runs
def test_short_scenario_run(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    # rms_position_error is windowed on [10, 20] s: a 0.05 s run has no sample in it;
    # the run succeeds and the metric is reported as n/a (value None with a note)
    rc, out, err = run(short_run(tmp_path), capsys)
    assert rc == 0, err
    assert "Traceback" not in err
    assert "rms_position_error" in out

    with (tmp_path / "results.csv").open(newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0][0] == "time"
    for col in rows[0][1:]:
        inst, dot, var = col.partition(".")
        assert dot and var and inst in {"plant", "reference", "disturbance", "controller"}, col
    assert len(rows) == 1 + 51

    info = json.loads((tmp_path / "run.json").read_text())
    assert info["status"] == "ok"
    assert info["step_size"] == 0.001
    assert info["algorithm"] == "gauss-seidel"
    assert info["wall_time_s"] > 0
    assert {"python", "fmpy", "pythonfmu", "numpy"} <= set(info["versions"])
    rms = info["metrics"]["rms_position_error"]
    assert rms["value"] is None
    assert rms["note"]
    assert info["metrics"]["max_abs_angle"]["value"] > 0


def test_run_writes_results_and_run_json(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    path = short_pendulum_yaml(tmp_path)
    out_dir = tmp_path / "out"
    rc, out, err = run(
        ["run", str(path), "--stop", "0.05", "--no-progress", "--out", str(out_dir)], capsys
    )
    assert rc == 0, err
    assert "results:" in out

    with (out_dir / "results.csv").open(newline="") as fh:
        rows = list(csv.reader(fh))
    header = rows[0]
    assert header[0] == "time"
    assert "plant.angle" in header
    assert "controller.u[1]" in header
    for col in header[1:]:
        inst, dot, var = col.partition(".")
        assert dot and var and inst in {"plant", "reference", "disturbance", "controller"}, col
    assert len(rows) == 1 + 51
    assert float(rows[-1][0]) == pytest.approx(0.05)

    info = json.loads((out_dir / "run.json").read_text())
    assert info["status"] == "ok"
    assert info["step_size"] == 0.001
    assert info["stop_time"] == 0.05
    assert info["algorithm"] == "gauss-seidel"
    assert info["steps"] == 50
    assert info["wall_time_s"] > 0
    assert {"python", "fmpy", "pythonfmu", "numpy"} <= set(info["versions"])
    rms = info["metrics"]["rms_position_error"]
    assert rms["unit"] == "rad"
    assert 0 < rms["value"] < 0.1
    assert set(info["metrics"]) >= {"max_abs_control", "max_abs_angle", "min_g_hat"}


def test_build_validates_every_fmu(capsys: pytest.CaptureFixture[str], fmu_dir: Path) -> None:
    rc, out, err = run(["build"], capsys)
    assert rc == 0, err
    lines = out.strip().splitlines()
    for name in FMU_NAMES:
        mine = [ln for ln in lines if ln.split()[0] == name]
        assert len(mine) == 1, out
        assert mine[0].endswith("validation: no message"), mine[0]


def test_list(capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, _ = run(["list"], capsys)
    assert rc == 0
    names = {ln.split()[0] for ln in out.strip().splitlines()}
    assert {"pendulum-ffb", "pendulum-fb"} <= names
