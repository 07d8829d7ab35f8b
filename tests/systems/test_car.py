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

CASES = ["car-fuzzy-ekf", "car-fuzzy-noekf", "car-const-ekf"]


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


def test_car_runs_bounded(runs: dict) -> None:
    for n, info in runs.items():
        assert _m(info, "max_abs_tau_r") < 1e4, n
        assert _m(info, "true_rms_ex_steady") < 0.2 and _m(info, "true_rms_ey_steady") < 0.01, n
