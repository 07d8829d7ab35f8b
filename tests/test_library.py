"""fuzzycosim as a library: one namespace, a workspace in the user's folder, a Python API
equal to the CLI, and the examples/ scripts."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import fuzzycosim
from fuzzycosim.cli import main

ROOT = Path(__file__).resolve().parent.parent


def test_public_api() -> None:
    from importlib import metadata

    assert fuzzycosim.__version__ == metadata.version("fuzzycosim")
    for name in fuzzycosim.__all__:
        assert hasattr(fuzzycosim, name), name
    assert {"run", "RunResult", "Execution", "load_system", "Workspace"} <= set(fuzzycosim.__all__)


def test_version_option(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0
    assert capsys.readouterr().out.strip() == f"fuzzycosim {fuzzycosim.__version__}"


def test_run_equals_the_cli_bit_for_bit(fmu_dir: Path, tmp_path: Path) -> None:
    """fuzzycosim.run() applies the design as `fuzzycosim run` does: same samples, bit for bit."""
    api = fuzzycosim.run("pendulum-ffb", stop=1.0, out=tmp_path / "api", workspace=ROOT)
    assert main(["--workspace", str(ROOT), "run", "pendulum-ffb", "--stop", "1.0", "--out",
                 str(tmp_path / "cli"), "--no-progress"]) == 0
    csv = np.genfromtxt(tmp_path / "cli" / "results.csv", delimiter=",", names=True, deletechars="")
    np.testing.assert_array_equal(api.time, csv["time"])
    for name, values in api.signals.items():
        np.testing.assert_array_equal(values, csv[name], err_msg=name)
    cli_info = json.loads((tmp_path / "cli" / "run.json").read_text())
    assert api.info["design"] == cli_info["design"] and api.info["design"]["parameters"]["K[1,1]"] > 0
    assert api.units["plant.angle"] == "rad" and api.status == "ok"
    columns = {c["name"]: c for c in cli_info["columns"]}
    assert columns["plant.angle"]["unit"] == "rad" and columns["time"]["unit"] == "s"
    assert columns["controller.u[1]"]["description"]
    frame = api.to_pandas() if _has("pandas") else None
    if frame is not None:
        assert frame.shape == (len(api.time), len(api.signals))


def _has(module: str) -> bool:
    import importlib.util

    return importlib.util.find_spec(module) is not None


@pytest.mark.parametrize("script, args, expect", [
    ("run_pendulum.py", ["0.5"], "pendulum-ffb: status ok"),
    ("compare_controllers.py", ["0.5"], "FFB / FB = "),
    ("fmu_in_fmpy.py", [], "angle after 0.5 s with no force"),
    ("sweep_mass.py", ["0.2"], "m = 0.120 kg: ok"),
])
def test_examples_run(script: str, args: list[str], expect: str, fmu_dir: Path) -> None:
    """Each example runs from the repository root (its workspace) and prints what it says."""
    proc = subprocess.run([sys.executable, str(ROOT / "examples" / script), *args], cwd=str(ROOT),
                          capture_output=True, text=True, timeout=600, check=False)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert expect in proc.stdout


@pytest.mark.slow
def test_non_editable_install_writes_only_into_the_working_folder(tmp_path: Path) -> None:
    """A regular (non-editable) install: the distribution holds only the fuzzycosim package;
    the quick-start run from an empty folder writes build/ and runs/ there and nothing into
    site-packages; `import fuzzycosim; fuzzycosim.run(...)` works from another folder."""
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, capture_output=True)
    py = venv / "bin" / "python"
    site = Path(subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                               capture_output=True, text=True, check=True).stdout.strip())
    # dependencies from this environment (no downloads), the project itself as a wheel
    deps = [p for p in sys.path if p.endswith("site-packages")]
    (site / "_fcs_test_deps.pth").write_text("\n".join(deps) + "\n")
    import shutil

    src = tmp_path / "src"  # a copy: building in place would leave build/lib in the checkout
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(".venv", "build", "runs", ".git", "__pycache__",
                                                             "*.egg-info", ".pytest_cache", ".ruff_cache"))
    pip = subprocess.run([str(py), "-m", "pip", "install", "--quiet", "--no-deps",
                          str(src)], capture_output=True, text=True, timeout=600, check=False)
    assert pip.returncode == 0, pip.stderr[-2000:]
    before = {p.name for p in site.iterdir()}
    ours = {n for n in before if n.lower().startswith("fuzzycosim")}
    assert {n for n in ours if not n.endswith(".dist-info")} == {"fuzzycosim"}
    assert not ({"controllers", "fmus", "orchestrator", "systems", "benchmarks"} & before)
    work = tmp_path / "work"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH",)}
    run = subprocess.run([str(venv / "bin" / "fuzzycosim"), "run", "pendulum-ffb", "--stop", "0.2", "--no-progress"],
                         cwd=str(work), capture_output=True, text=True, timeout=900, env=env, check=False)
    assert run.returncode == 0, run.stderr[-2000:]
    assert sorted(p.name for p in work.iterdir()) == ["build", "runs"]
    assert (work / "runs" / "pendulum-ffb" / "results.csv").exists()
    assert {p.name for p in site.iterdir()} == before  # nothing written into site-packages
    other = tmp_path / "other"
    other.mkdir()
    code = "import fuzzycosim; r = fuzzycosim.run('pendulum-ffb', stop=0.2); print(r.status, len(r.time))"
    api = subprocess.run([str(py), "-c", code], cwd=str(other), capture_output=True, text=True, timeout=900,
                         env=env, check=False)
    assert api.returncode == 0, api.stderr[-2000:]
    assert api.stdout.split() == ["ok", "201"]


def test_set_on_a_connected_input_is_an_error(fmu_dir: Path, tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["--workspace", str(ROOT), "run", "pendulum-ffb", "--stop", "0.01", "--out", str(tmp_path),
               "--no-progress", "--set", "plant.force=1"])
    assert rc == 2
    err = capsys.readouterr().err.strip()
    assert err == ("fuzzycosim: error: --set plant.force: that input is driven by the connection "
                   "controller.u[1] -> plant.force; set a parameter or an unconnected input")


def test_every_command_has_help_with_examples(capsys: pytest.CaptureFixture[str]) -> None:
    from fuzzycosim.cli import _parser

    parser = _parser()
    commands = parser._subparsers._group_actions[0].choices  # noqa: SLF001 - argparse has no public accessor
    for name, sub in commands.items():
        text = sub.format_help()
        assert "examples:" in text and f"fuzzycosim {name}" in text, name
        for action in sub._actions:  # noqa: SLF001
            if action.dest not in ("help",):
                assert action.help, f"{name} {action.dest} has no help"


def test_list_names_every_system_and_each_is_in_the_readme(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["list"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    names = fuzzycosim.available_systems()
    # one entry per system: its name, then (indented) the whole description, components and file
    assert [ln for ln in lines if not ln.startswith(" ")] == names
    assert len(lines) == 4 * len(names)
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    missing = [n for n in names if f"`{n}`" not in readme]
    assert not missing, f"systems not in the README: {missing}"


def test_sweep_axes_carry_units(fmu_dir: Path) -> None:
    """The sweep summary labels a swept parameter and a metric with their units."""
    from fuzzycosim.sweep import SweepSpec, _axis, parse_range, sweep_units

    spec = SweepSpec(systems=("pendulum-ffb",), params=(parse_range("plant.m=0.08:0.12:3"),))
    units = sweep_units(spec, fmu_dir)
    assert units["plant.m"] == "kg" and units["rms_position_error"] == "rad"
    assert _axis("plant.m", units) == "plant.m [kg]" and _axis("min_g_hat", units) == "min_g_hat"
