"""Hostile and careless inputs to the CLI and the system-file loader: each one line, exit 2."""

from __future__ import annotations

import resource
import time
from pathlib import Path

import pytest

from fuzzycosim.cli import main
from fuzzycosim.orchestrator.errors import SystemStructureError
from fuzzycosim.orchestrator.loader import load_system, systems_dir

ROOT = Path(__file__).resolve().parents[2]
BASE = (systems_dir() / "pendulum-ffb.yaml").read_text()


def test_yaml_alias_bomb_is_refused_quickly(tmp_path: Path) -> None:
    """A 1 KB 'billion laughs' YAML: refused in well under a second, memory unchanged."""
    lines = ['a: &a ["x","x","x","x","x","x","x","x","x"]']
    for i in range(1, 10):
        prev = chr(ord("a") + i - 1)
        lines.append(f"{chr(ord('a') + i)}: &{chr(ord('a') + i)} [{', '.join([f'*{prev}'] * 9)}]")
    path = tmp_path / "bomb.yaml"
    path.write_text("\n".join(lines) + "\ndescription: *j\n")
    assert path.stat().st_size < 2000
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    t0 = time.perf_counter()
    with pytest.raises(SystemStructureError, match="aliases"):
        load_system(path)
    assert time.perf_counter() - t0 < 1.0
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss0 < 50_000  # kB


def test_duplicate_component_is_an_error(tmp_path: Path) -> None:
    path = tmp_path / "dup.yaml"
    path.write_text(BASE.replace("components:\n", "components:\n  plant:\n    fmu: InvertedPendulum\n", 1))
    with pytest.raises(SystemStructureError, match="duplicate key 'plant'"):
        load_system(path)


def test_deep_nesting_is_an_error(tmp_path: Path) -> None:
    path = tmp_path / "deep.yaml"
    path.write_text("description: " + "[" * 5000 + "]" * 5000 + "\n")
    with pytest.raises(SystemStructureError, match="nested deeper|nested too deeply"):
        load_system(path)


@pytest.mark.parametrize("args, message", [
    (["--stop", "1e300"], "--stop 1e+300 is above the largest accepted value"),
    (["--init-tolerance", "nan"], "--init-tolerance must be a finite number > 0"),
    (["--realtime", "1e-300"], "--realtime 1e-300 is below the smallest accepted factor"),
    (["--set", "plant.n_substeps=4294967301"], "plant.n_substeps = 4294967301 is outside the FMI Integer range"),
])
def test_cli_inputs_out_of_range(args: list[str], message: str, fmu_dir: Path, tmp_path: Path,
                                 capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["--workspace", str(ROOT), "run", "pendulum-ffb", "--out", str(tmp_path), "--no-progress", *args])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and err.startswith("fuzzycosim: error: ") and "\n" not in err, err
    assert message in err, err


def test_sweep_scheduler_address_is_checked(capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["sweep", "pendulum-ffb", "--seeds", "1..2", "--scheduler", "garbage"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "expected an address like tcp://HOST:PORT" in err
