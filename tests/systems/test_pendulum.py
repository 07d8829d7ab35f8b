"""Closed loops of seed 001 Example 1 against the paper's claims and the monolithic loop."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from benchmarks.monolithic import run_pendulum
from fuzzycosim.app import design_overrides, run_system
from fuzzycosim.orchestrator.execution import Execution
from fuzzycosim.orchestrator.loader import load_system
from fuzzycosim.orchestrator.observer import Recorder

pytestmark = pytest.mark.slow

SIGNALS = ["plant.angle", "plant.angular_velocity", "controller.u[1]", "controller.e[1]"]


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory, fmu_dir: Path) -> dict[str, dict]:
    """Both scenarios run end to end through the CLI's run function (20 s each)."""
    out = tmp_path_factory.mktemp("runs")
    info = {}
    for name in ("pendulum-ffb", "pendulum-fb"):
        info[name] = run_system(name, out_dir=out / name, progress=False)
        info[name]["out"] = out / name
    return info


def _design_overrides(info: dict) -> dict[str, float]:
    return design_overrides(info["design"])


@pytest.mark.parametrize("name", ["pendulum-ffb", "pendulum-fb"])
def test_cosimulation_equals_monolithic(name: str, runs: dict, fmu_dir: Path) -> None:
    """Same step, same order: the co-simulated trajectory equals the plain loop to 1e-9."""
    system = load_system(name)
    overrides = _design_overrides(runs[name])
    n = 5000  # 5 s of the 20 s scenario keeps the test short; the loop is the same
    ex = Execution(system, fmu_dir, stop_time=5.0, parameter_overrides=overrides)
    rec = Recorder(SIGNALS)
    ex.add_observer(rec)
    ex.run()
    mono = run_pendulum(system, overrides, n_steps=n)
    assert rec.time.shape == mono["time"].shape == (n + 1,)
    np.testing.assert_array_equal(rec.time, mono["time"])
    for sig in SIGNALS:
        assert np.max(np.abs(rec.series(sig) - mono[sig])) <= 1e-9, sig


def test_ffb_residual_error_against_fb(runs: dict) -> None:
    """Seed 001 Fig. 4 (baseline: the FB controller), the default run as one draw of the
    values the paper does not print: the paper shows FFB leaving a smaller residual
    position error than FB; here, with the gain of LMI (27) in the M form with F = +f/g
    (K = 17.049, P = 48.92), the two are equal to 0.1 %.

    Metric: RMS of e = xd - x1 over [10 s, 20 s]. Measured with the default parameters:
    FFB 1.3015e-3 rad, FB 1.3024e-3 rad (ratio 0.9993; with F = -f/g, K = 16.996: 1.313e-3
    against 1.309e-3, ratio 1.003; with the former c(rho1) = 1/(2 rho1^2), K = 18.93:
    0.883). The ordering over the guessed values is a distribution
    (``systems/sweeps/pendulum-ffb-fb.yaml``, ``docs/studies/pendulum-ffb-fb.md``), not
    this one number. Both runs are deterministic; asserted: the ratio lies within
    [0.95, 1.05], so a change that moves this draw by 5 % shows up here.
    """
    ffb = runs["pendulum-ffb"]["metrics"]["rms_position_error"]["value"]
    fb = runs["pendulum-fb"]["metrics"]["rms_position_error"]["value"]
    assert 0.95 < ffb / fb < 1.05, (ffb, fb)


@pytest.mark.parametrize("name", ["pendulum-ffb", "pendulum-fb"])
def test_loops_bounded_and_projections_hold(name: str, runs: dict) -> None:
    """Bounded signals; tr(theta_f^T theta_f) <= theta_bar_f; lambda_min(G_hat) >= g_min."""
    info = runs[name]
    m = info["metrics"]
    # the reference has amplitude pi/30 = 0.105 rad and x(0) = pi/60: 0.2 rad bounds the
    # transient with a margin; 50 N is far above the 1.5 N the loop needs
    assert m["max_abs_angle"]["value"] < 0.2
    assert m["max_abs_control"]["value"] < 50.0
    assert m["max_theta_f_norm"]["value"] ** 2 <= 1e4  # theta_bar_f default
    assert m["min_g_hat"]["value"] >= 0.5  # g_min
    data = np.genfromtxt(info["out"] / "results.csv", delimiter=",", names=True)
    assert np.all(np.isfinite(data["plantangle"]))
    assert data.shape[0] == 20001


def test_run_metadata_complete(runs: dict) -> None:
    """run.json holds the system, the step, the algorithm, versions, wall time and metrics."""
    info = json.loads((runs["pendulum-ffb"]["out"] / "run.json").read_text())
    for key in ("system", "step_size", "algorithm", "versions", "wall_time_s", "metrics",
                "real_time_factor", "design", "structure"):
        assert key in info, key
    assert info["status"] == "ok"
    assert info["algorithm"] == "gauss-seidel"
    assert info["order"][0] == "plant" and info["order"][-1] == "controller"


def test_plots_written(tmp_path: Path, runs: dict) -> None:
    """--plot writes Fig. 3 and Fig. 4 style PNGs (Fig. 4 overlays the FB run)."""
    out = tmp_path / "pendulum-ffb"
    # reuse the FB results of the fixture as the comparison run
    fb_dir = tmp_path / "pendulum-fb"
    fb_dir.mkdir()
    for f in ("results.csv", "run.json"):
        (fb_dir / f).write_bytes((runs["pendulum-fb"]["out"] / f).read_bytes())
    info = run_system("pendulum-ffb", out_dir=out, stop=20.0, plot=True, progress=False)
    for name in ("fig3_tracking.png", "fig4_ffb_vs_fb.png", "control_split.png"):
        p = out / name
        assert p.exists() and p.stat().st_size > 10_000, name
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert set(info["plots"]) >= {"fig3_tracking.png", "fig4_ffb_vs_fb.png"}
