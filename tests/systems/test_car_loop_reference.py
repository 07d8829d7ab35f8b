"""Seed 002: the co-simulated car loop against a continuous-time reference of the whole loop.

The reference (``car_reference.py``) integrates plant, kinematic law (24) with constant
gains (65), adaptation (41), differentiator filter and torque law (56) together with
``solve_ivp`` (DOP853, rtol = atol = 1e-10), from the paper's equations and independently
of the FMUs. The co-simulation runs ``car-const-raw`` with the sensor noise switched off
(the raw "sensors" then return the true pose and wheel speeds), so the only difference
left is the sampling: torques held over the 1e-4 s step, the kinematic controller at
1 ms, the adaptation and the filter by Euler steps.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from fuzzycosim.app import run_system
from fuzzycosim.orchestrator.errors import FMUError

sys.path.insert(0, str(Path(__file__).resolve().parent))
from car_reference import LoopConfig, simulate_continuous  # noqa: E402

pytestmark = pytest.mark.slow

NOISE_OFF = {"sensors.encoder_std": 0.0, "sensors.compass_std": 0.0, "sensors.position_std": 0.0}


def _run(tmp: Path, stop: float, sets: dict[str, float]) -> tuple[np.ndarray, np.ndarray]:
    import csv

    run_system("car-const-raw", out_dir=tmp, stop=stop, progress=False, record_decimation=10,
               sets={**NOISE_OFF, **sets})
    with open(tmp / "results.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    head, data = rows[0], np.array(rows[1:], dtype=float)
    cols = ["plant.pose[1]", "plant.pose[2]", "plant.pose[3]", "plant.eta[1]", "plant.eta[2]",
            "torque.p_hat[1]", "torque.p_hat[2]", "torque.p_hat[3]"]
    return data[:, head.index("time")], data[:, [head.index(c) for c in cols]]


def test_sampled_loop_matches_the_continuous_loop_over_the_first_second(tmp_path: Path,
                                                                        fmu_dir: Path) -> None:
    """Whole loop over [0, 1] s from (-3, 2, 5.68), C = 1e-3 (the scenarios' value).

    Measured (co-simulation against solve_ivp, max over the recorded 1 ms samples): pose
    3.1e-3 m, wheel speeds 0.94 rad/s (of 110 peak), p_hat 2.0e-2 (of 0.84 peak). Most
    of it is the kinematic controller's 1 ms hold: the same loop emulated with the
    kinematic law at 1e-4 s gives 1.0e-3 m. Tolerances: pose 5e-3 m, wheel speeds
    2 rad/s (2 % of the peak), p_hat 0.04, a margin of about 2 over the measured values.
    """
    t, cosim = _run(tmp_path / "cosim", 1.0, {})
    keep = (t > 0) & (t <= 1.0 + 1e-9)
    t, cosim = t[keep], cosim[keep]
    ref = simulate_continuous(LoopConfig(pose0=(-3.0, 2.0, 5.68), C=1e-3), t)
    ref = ref[:, [0, 1, 2, 3, 4, 7, 8, 9]]
    err = np.abs(cosim - ref)
    assert err[:, :3].max() < 5e-3, err[:, :3].max()
    assert err[:, 3:5].max() < 2.0, err[:, 3:5].max()
    assert err[:, 5:].max() < 0.04, err[:, 5:].max()


def test_printed_adaptation_gain_diverges_when_sampled(tmp_path: Path, fmu_dir: Path) -> None:
    """With the printed C = 5 I the sampled loop at the paper's T = 1e-4 s leaves the plant's
    range within 0.1 s (a plain-Python emulation of the same sampled loop diverges at
    12.7 ms from (-3, 2), and for every step tried down to 2e-6 s from the printed pose
    (-30, 20, 5.68)). The continuous loop itself is ill-conditioned at C = 5: see the next test."""
    with pytest.raises(FMUError, match="diverged|exceeds"):
        run_system("car-const-raw", out_dir=tmp_path, stop=0.1, progress=False,
                   sets={**NOISE_OFF, "torque.C": 5.0})


def test_printed_adaptation_gain_makes_the_continuous_loop_solver_dependent() -> None:
    """At C = 5 I the continuous loop's p_hat is not determined to better than tens of
    units by solve_ivp at the tightest tolerances (measured over [0, 1] s from (-3, 2):
    DOP853 rtol 1e-10 against 1e-12 differ by 87 in p_hat, 50 rad/s in the wheel speeds,
    8e-3 m in the pose; LSODA and Radau at 1e-10 by 57 and 63), while at C = 1e-3 the same
    solvers agree to 1e-9. Asserted: difference in p_hat above 1 at C = 5 and below 1e-6
    at C = 1e-3 (the regressor's entries reach |w eta_c| ~ 1e4 during the transient, so
    the adaptation p_hat' = -C Y^T eta~ has time constants far below a microsecond)."""
    t = np.arange(1, 1001) * 1e-3
    for C, check in ((5.0, lambda d: d > 1.0), (1e-3, lambda d: d < 1e-6)):
        cfg = LoopConfig(pose0=(-3.0, 2.0, 5.68), C=C)
        a = simulate_continuous(cfg, t, rtol=1e-10, atol=1e-10)
        b = simulate_continuous(cfg, t, rtol=1e-12, atol=1e-12)
        d = float(np.abs(a[:, 7:10] - b[:, 7:10]).max())
        assert check(d), (C, d)


def test_printed_adaptation_gain_with_the_exact_command_derivative_is_well_posed() -> None:
    """Seed 002 backstepping (56) needs eta_c'; the solver dependence above comes from the
    filtered difference (tau_f = 0.01 s, a project choice), not from C = 5 I. With the
    exact eta_c' (chain rule through (24), (41), (48); ``derivative="exact"``) LSODA,
    Radau and DOP853 at rtol = atol = 1e-8 and 1e-10 agree on p_hat(1 s) from (-3, 2, 5.68)
    to 1e-5: (145.5857, 37.4519, 24.1768) (measured spread 7e-6). Asserted: spread below
    1e-4 and the value to 1e-3."""
    cfg = LoopConfig(pose0=(-3.0, 2.0, 5.68), C=5.0, derivative="exact")
    t = np.array([0.0, 1.0])
    ends = [simulate_continuous(cfg, t, rtol=rt, atol=rt, method=m)[-1, 7:10]
            for m, rt in (("LSODA", 1e-8), ("LSODA", 1e-10), ("Radau", 1e-8), ("DOP853", 1e-8),
                          ("DOP853", 1e-10))]
    spread = np.ptp(np.array(ends), axis=0)
    assert np.all(spread < 1e-4), spread
    np.testing.assert_allclose(ends[-1], [145.5857, 37.4519, 24.1768], atol=1e-3)


def test_printed_adaptation_gain_runs_sampled_with_the_newest_signals(tmp_path: Path,
                                                                      fmu_dir: Path) -> None:
    """C = 5 I from (-3, 2, 5.68) with the adaptation stepped on the signals just received
    (``torque.adapt_newest = 1``, backward rectangle) at a base step of 2.5e-5 s (kinematic
    law at 2.5e-4 s): the sampled loop stays bounded (peak torque 3.2e5 N m) and its pose
    stays within 1.29e-2 m of the continuous loop over the first second, measured against
    solve_ivp at rtol 1e-10 and 1e-12 alike. Pointwise the wheel speeds and p_hat differ
    by 64 rad/s and 52, as the solvers differ among themselves (previous test): at C = 5
    only the pose is a determined quantity. Tolerance: pose 2.5e-2 m (margin 2)."""
    from fuzzycosim.orchestrator.plots import read_results_csv

    run_system("car-const-raw", out_dir=tmp_path, stop=1.0, step=2.5e-5, progress=False,
               record_decimation=40, sets={**NOISE_OFF, "torque.C": 5.0, "torque.adapt_newest": 1})
    s = read_results_csv(tmp_path / "results.csv")
    keep = s["time"] > 0
    t = s["time"][keep]
    pose = np.stack([s[f"plant.pose[{i}]"][keep] for i in (1, 2, 3)], axis=1)
    ref = simulate_continuous(LoopConfig(pose0=(-3.0, 2.0, 5.68), C=5.0), t)
    assert np.abs(pose - ref[:, :3]).max() < 2.5e-2


def test_printed_adaptation_gain_scenario_runs(tmp_path: Path, fmu_dir: Path) -> None:
    """``car-fuzzy-ekf-c5`` (C = 5 I, fuzzy gains, EKF, sensor noise, base step 1e-5 s)
    stays bounded and settles: measured over 20 s, below 0.2 m from 0.974 s, peak torque
    2.4e5 N m. Run here for 2 s (about 20 s of wall time): asserted settled below 0.2 m
    before 1.2 s."""
    info = run_system("car-fuzzy-ekf-c5", out_dir=tmp_path, stop=2.0, progress=False)
    assert info["status"] == "ok"
    assert float(info["metrics"]["settling_time_0p2"]["value"]) < 1.2
