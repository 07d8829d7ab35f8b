"""Seed 002: the paper's qualitative orderings on the car, from true tracking errors.

The true errors compare the plant's pose with the reference (in the car frame), whatever
pose the controller is fed (EKF estimate or dead reckoning). Runs are deterministic
(seeded sensor noise).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from orchestrator.cli import run_system

pytestmark = pytest.mark.slow

CASES = ["car-fuzzy-ekf", "car-fuzzy-noekf", "car-fuzzy-raw", "car-const-ekf"]


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory, fmu_dir: Path) -> dict[str, dict]:
    out = tmp_path_factory.mktemp("car")
    return {n: run_system(n, out_dir=out / n, progress=False) for n in CASES}


def _m(info: dict, key: str) -> float:
    return float(info["metrics"][key]["value"])


def test_fuzzy_gains_converge_faster_than_constant(runs: dict) -> None:
    """Fig. 5a,b: over [0, 8] s the fuzzy-scheduled gains leave smaller true errors than
    k = 5. Measured (EKF on): ex 0.454 vs 0.494 m, ey 0.197 vs 0.236 m; threshold 0.95."""
    for key in ("true_rms_ex_0_8", "true_rms_ey_0_8"):
        assert _m(runs["car-fuzzy-ekf"], key) < 0.95 * _m(runs["car-const-ekf"], key), key


def test_ekf_improves_the_steady_state(runs: dict) -> None:
    """Fig. 5c,d: with the EKF the true lateral error over [15, 20] s is smaller than with
    encoder dead reckoning. Measured 1.3e-4 m against 1.06e-3 m; threshold: half."""
    ekf = _m(runs["car-fuzzy-ekf"], "true_rms_ey_steady")
    dr = _m(runs["car-fuzzy-noekf"], "true_rms_ey_steady")
    assert ekf < 0.5 * dr, (ekf, dr)


def test_fuzzy_settles_sooner_than_constant_and_linear(runs: dict, tmp_path: Path) -> None:
    """The true position error stays below 0.2 m from 1.22 s on with fuzzy gains against
    1.37 s with k = 5 (threshold: at least 5 % sooner); the linear gains (66) never get
    there from this pose: kx = 5|ex| = 18 at the start drives torques past the plant's
    1e5 N m bound within 0.02 s."""
    from orchestrator.errors import FMUError

    fuzzy = _m(runs["car-fuzzy-ekf"], "settling_time_0p2")
    const = _m(runs["car-const-ekf"], "settling_time_0p2")
    assert fuzzy < 0.95 * const, (fuzzy, const)
    with pytest.raises(FMUError, match="exceeds its bound"):
        run_system("car-linear-ekf", out_dir=tmp_path, stop=0.5, progress=False)


def test_ekf_against_raw_sensor_feedback(runs: dict) -> None:
    """Against feeding back the raw noisy sensors the EKF does *not* measurably lower the
    true steady lateral error: over 50 noise seeds (``systems/sweeps/car-noise.yaml``,
    [5, 10] s) EKF / raw ranges over 0.950 .. 1.075, median 0.998, EKF lower in 25 of 50.
    This seed over [15, 20] s: 1.30e-4 against 1.53e-4 m. Asserted: within the band
    [0.8, 1.1] the 50 seeds span (the paper's "EKF better" is not supported). p_hat varies
    less with the EKF in all 50 seeds (std ratio 0.973 .. 0.995): strictly less here."""
    ekf, raw = runs["car-fuzzy-ekf"], runs["car-fuzzy-raw"]
    ratio = _m(ekf, "true_rms_ey_steady") / _m(raw, "true_rms_ey_steady")
    assert 0.8 < ratio < 1.1, ratio
    assert _m(ekf, "p_hat1_std_5_20") < _m(raw, "p_hat1_std_5_20")


def test_car_runs_bounded(runs: dict) -> None:
    for n, info in runs.items():
        assert _m(info, "max_abs_tau_r") < 1e4, n
        assert _m(info, "true_rms_ex_steady") < 0.2 and _m(info, "true_rms_ey_steady") < 0.01, n


def test_lateral_slip_is_compensated(tmp_path: Path) -> None:
    """Fig. 7: a 0.1 m lateral slip at 5, 10 and 15 s (scenario file) is not filtered out
    by the EKF (the estimate stays within 3 cm of the true y) and the loop compensates
    each one: the true lateral error jumps to about 0.09 m and is below a third of that
    from 2 s after the slip on. Measured for each step: 0.0005-0.0015 m before, 0.090-0.092
    m right after, 0.0115-0.0117 m over [t + 2, t + 3] s."""
    import numpy as np

    from orchestrator.metrics import evaluate_signal
    from orchestrator.plots import read_results_csv

    scenario = Path(__file__).resolve().parents[2] / "systems" / "scenarios" / "car-slip-every-5s.yaml"
    run_system("car-fuzzy-ekf", out_dir=tmp_path, stop=18.0, progress=False, scenario=scenario)
    s = read_results_csv(tmp_path / "results.csv")
    t = s["time"]
    ey = evaluate_signal("-sin(plant.pose[3])*(reference.qr[1]-plant.pose[1]) + "
                         "cos(plant.pose[3])*(reference.qr[2]-plant.pose[2])", s, "ey")
    for t0 in (5.0, 10.0, 15.0):
        before = np.abs(ey[(t >= t0 - 0.2) & (t < t0)]).max()
        jump = np.abs(ey[(t >= t0) & (t < t0 + 0.2)]).max()
        late = np.abs(ey[(t >= t0 + 2.0) & (t <= t0 + 3.0)]).max()
        assert before < 0.01 and jump > 0.05 and late < jump / 3, (t0, before, jump, late)
    assert np.abs(s["ekf.pose_hat[2]"] - s["plant.pose[2]"])[t >= 4.0].max() < 0.03


def test_paper_initial_pose_is_not_physical(tmp_path: Path) -> None:
    """The printed initial pose (-30, 20) asks for torques beyond any physical actuator:
    the plant rejects a torque above its 1e5 N m bound within milliseconds, with a message."""
    from orchestrator.errors import FMUError

    with pytest.raises(FMUError, match="exceeds its bound"):
        run_system("car-fuzzy-ekf-paper-pose", out_dir=tmp_path, stop=0.1, progress=False)
