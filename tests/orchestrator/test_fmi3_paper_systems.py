"""Every paper system with all its components as FMI 3.0 FMUs (``build/fmus/3.0``) gives
bit for bit the run of its FMI 2.0 components: the same recorded columns (array elements
under the FMI 2.0 names), the same values at every step."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fuzzycosim.app import design_overrides, ensure_design
from fuzzycosim.orchestrator.errors import FMUError
from fuzzycosim.orchestrator.execution import Execution
from fuzzycosim.orchestrator.loader import available_systems, load_system
from fuzzycosim.orchestrator.observer import Recorder

ROOT = Path(__file__).resolve().parents[2]
SYSTEMS = available_systems()


def _run(system, fmu_dir: Path, overrides: dict[str, float], stop: float) -> tuple[Recorder, str | None]:  # noqa: ANN001
    ex = Execution(system, fmu_dir, stop_time=stop, parameter_overrides=overrides)
    rec = Recorder(["*"])
    ex.add_observer(rec)
    try:
        ex.run()
    except FMUError as exc:  # a system that diverges by design fails the same way under both
        return rec, f"{exc.instance} at t = {exc.time}"
    return rec, None


@pytest.mark.slow
@pytest.mark.parametrize("name", SYSTEMS)
def test_paper_system_fmi3_equals_fmi2(name: str, fmu_dir: Path, fmu3_dir: Path) -> None:
    system = load_system(name)
    overrides = design_overrides(ensure_design(system, ROOT / "build")) if system.study.design else {}
    stop = 0.05 if name.startswith("car") else 0.2  # the car runs at 1e-4 s
    two, err2 = _run(system, fmu_dir, overrides, stop)
    three, err3 = _run(system, fmu3_dir, overrides, stop)
    assert err3 == err2  # car-linear-ekf diverges (seed 002 (66)): at the same step under both
    assert three.names == two.names and len(two.names) > 10
    assert two.n_rows > 10
    np.testing.assert_array_equal(three.data, two.data)


def test_cli_run_with_fmi3_components(tmp_path: Path, fmu_dir: Path, fmu3_dir: Path,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    """``fuzzycosim run --fmi 3`` runs the FMI 3.0 builds and writes the FMI 2.0 run's results.csv byte for byte."""
    import json

    from fuzzycosim.cli import main

    for version in ("2", "3"):
        rc = main(["run", "pendulum-ffb", "--stop", "0.5", "--fmi", version, "--no-progress",
                   "--out", str(tmp_path / version), "--build-dir", str(fmu_dir.parent)])
        assert rc == 0, capsys.readouterr()
    assert (tmp_path / "3" / "results.csv").read_bytes() == (tmp_path / "2" / "results.csv").read_bytes()
    fmus = json.loads((tmp_path / "3" / "run.json").read_text())["fmus"]
    assert all("/3.0/" in f["path"] for f in fmus.values())
