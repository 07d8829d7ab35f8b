"""Seed 002: the paper's claims on the car, each against the paper's own baseline.

Every test names the figure and the baseline it compares with. Errors are true errors:
the plant's pose against the reference in the car frame, whatever pose the controller is
fed (EKF estimate, encoder dead reckoning or raw sensors). Co-simulated runs are
deterministic (sensor noise seed 11) and start from the substituted pose (-3, 2, 5.68)
with C = 1e-3 (the printed pose and C = 5 I diverge when sampled: see
``test_car_loop_reference.py`` and the last test here); the comparison that cannot be
sampled at the paper's T (linear gains (66)) is made on the continuous-time loop of
``car_reference.py``.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from fuzzycosim.app import run_system
from fuzzycosim.orchestrator.errors import FMUError

sys.path.insert(0, str(Path(__file__).resolve().parent))
from car_reference import LoopConfig, loop_signals, simulate_continuous  # noqa: E402

pytestmark = pytest.mark.slow

CASES = ["car-fuzzy-ekf", "car-fuzzy-noekf", "car-fuzzy-raw", "car-const-ekf"]
#: the true kinematic and dynamic parameters as starting estimates (a = 1/r, beta = b/r)
EXACT_START = {"kinematic.a0": 1 / 0.15, "kinematic.b0": 0.75 / 0.15, "torque.p0[1]": 0.3793,
               "torque.p0[2]": -0.0143, "torque.p0[3]": 0.0135, "torque.theta0[1]": 0.075,
               "torque.theta0[2]": 0.1}


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory, fmu_dir: Path) -> dict[str, dict]:
    out = tmp_path_factory.mktemp("car")
    info = {n: run_system(n, out_dir=out / n, progress=False) for n in CASES}
    info["exact-start"] = run_system("car-fuzzy-ekf", out_dir=out / "exact", progress=False, sets=EXACT_START)
    return info


def _m(info: dict, key: str) -> float:
    return float(info["metrics"][key]["value"])


def test_fig5_fuzzy_against_constant_gains(runs: dict) -> None:
    """Fig. 5a,b, baseline the constant gains (65), k = 5, both with the EKF: the fuzzy
    gains leave smaller true errors over [0, 8] s and settle sooner. Measured: ex 0.4545
    against 0.4936 m, ey 0.1965 against 0.2360 m, below 0.2 m from 1.224 s against
    1.367 s. Threshold 0.95 (the runs are deterministic; 5 % separates "better" from
    "equal" with the measured 8-17 % in hand)."""
    fz, cst = runs["car-fuzzy-ekf"], runs["car-const-ekf"]
    for key in ("true_rms_ex_0_8", "true_rms_ey_0_8", "settling_time_0p2"):
        assert _m(fz, key) < 0.95 * _m(cst, key), key


def test_fig5_linear_gains_diverge_when_sampled(tmp_path: Path) -> None:
    """Fig. 5, baseline the linear gains (66): sampled at the paper's T = 1e-4 s (kinematic
    law at 1 ms) the loop leaves the plant's range at 0.047 s (wheel speeds 1.8e4 rad/s);
    no torque bound is involved (``tau_max`` = 1e9 N m). The continuous-time loop stays
    bounded: the comparison is made there (next test)."""
    with pytest.raises(FMUError, match="diverged"):
        run_system("car-linear-ekf", out_dir=tmp_path, stop=0.2, progress=False)


def test_fig5_linear_gains_run_to_the_end_at_a_finer_step(runs: dict, tmp_path: Path) -> None:
    """Fig. 5, baseline the linear gains (66), co-simulated where the sampled loop is
    bounded: ``car-linear-ekf-fine`` (base step 2.5e-5 s, adaptation on the newest signals,
    EKF at 1e-4 s, kinematic law at 1 ms) runs its 20 s. Measured: true RMS ex, ey over
    [0, 8] s 0.453, 0.361 m (fuzzy + EKF 0.4545, 0.1965), ex stalls at 0.211 m RMS over
    [15, 20] s (kx = 5|ex| vanishes with ex; the continuous loop's 0.21 m), never below
    0.2 m, peak torque 6.1e4 N m. Asserted: the run ends at 20 s; the fuzzy gains settle
    and the linear ones do not; the fuzzy lateral error over [0, 8] s below 0.7 times the
    linear one; the linear steady ex above 0.15 m."""
    lin = run_system("car-linear-ekf-fine", out_dir=tmp_path, progress=False)
    assert lin["status"] == "ok"
    assert math.isinf(_m(lin, "settling_time_0p2"))
    fz = runs["car-fuzzy-ekf"]
    assert math.isfinite(_m(fz, "settling_time_0p2"))
    assert _m(fz, "true_rms_ey_0_8") < 0.7 * _m(lin, "true_rms_ey_0_8")
    assert _m(lin, "true_rms_ex_steady") > 0.15


def test_fig5_fuzzy_against_constant_and_linear_in_continuous_time() -> None:
    """Fig. 5, baselines (65) and (66), on the continuous-time loop (solve_ivp, true pose fed
    back, no noise, C = 1e-3, from (-3, 2, 5.68)); the fuzzy gains are the project's
    scheduler taken as a static map. Measured over [0, 10] s:

    ======== ============ ============ =============== ===============
    gains    RMS ex 0-8   RMS ey 0-8   below 0.2 m at  peak torque
    ======== ============ ============ =============== ===============
    fuzzy    0.452 m      0.195 m      1.213 s         3.9e3 N m
    (65)     0.492 m      0.236 m      1.371 s         5.4e2 N m
    (66)     0.479 m      0.389 m      never (ex 0.21) 2.9e5 N m
    ======== ============ ============ =============== ===============

    Asserted: fuzzy below 0.95 x either baseline on both RMS errors, and the linear gains
    never settle below 0.2 m (kx = 5 |ex| vanishes with ex, so ex stalls at 0.21 m).
    """
    from fuzzycosim.controllers.car import FuzzyGainScheduler

    sched = FuzzyGainScheduler()
    t = np.arange(1, 10001) * 1e-3
    out = {}
    for name, cfg in (("fuzzy", LoopConfig(pose0=(-3.0, 2.0, 5.68), C=1e-3, gains="custom",
                                           gain_fn=lambda ex, ey, ef: sched.gains(ex, ey, ef))),
                      ("constant", LoopConfig(pose0=(-3.0, 2.0, 5.68), C=1e-3)),
                      ("linear", LoopConfig(pose0=(-3.0, 2.0, 5.68), C=1e-3, gains="linear"))):
        sig = loop_signals(cfg, t, simulate_continuous(cfg, t, rtol=1e-9, atol=1e-9))
        w = t <= 8.0
        dist = np.hypot(sig[:, 0], sig[:, 1])
        out[name] = (math.sqrt(np.mean(sig[w, 0] ** 2)), math.sqrt(np.mean(sig[w, 1] ** 2)), dist[t >= 9.0].max())
    for base in ("constant", "linear"):
        assert out["fuzzy"][0] < 0.95 * out[base][0], (base, out)
        assert out["fuzzy"][1] < 0.95 * out[base][1], (base, out)
    assert out["fuzzy"][2] < 0.2 and out["constant"][2] < 0.2 and out["linear"][2] > 0.2, out


def test_fig5_from_the_printed_pose_in_continuous_time() -> None:
    """Fig. 5 from the printed pose (-30, 20, 5.68), which cannot be sampled at T (see
    ``test_paper_initial_pose_diverges_when_sampled``), on the continuous-time loop
    (C = 1e-3, true pose fed back). Measured over [0, 10] s: fuzzy RMS ex, ey over [0, 8] s
    3.50 / 0.211 m, below 0.2 m from 1.330 s, peak torque 2.6e5 N m; constant gains (65)
    4.28 / 0.237 m, 1.259 s, 8.7e4 N m; the linear gains (66) blow up (the solver's step
    underflows). So from the printed pose the fuzzy gains leave the smaller errors but do
    not settle sooner. Asserted: fuzzy RMS ex below 0.9 x and ey below 0.95 x the
    constant gains'; fuzzy settling not earlier than the constant gains'; (66) fails."""
    from fuzzycosim.controllers.car import FuzzyGainScheduler

    sched = FuzzyGainScheduler()
    t = np.arange(1, 10001) * 1e-3
    pose = (-30.0, 20.0, 5.68)
    out = {}
    for name, cfg in (("fuzzy", LoopConfig(pose0=pose, C=1e-3, gains="custom",
                                           gain_fn=lambda ex, ey, ef: sched.gains(ex, ey, ef))),
                      ("constant", LoopConfig(pose0=pose, C=1e-3))):
        sig = loop_signals(cfg, t, simulate_continuous(cfg, t, rtol=1e-9, atol=1e-9))
        w = t <= 8.0
        above = np.nonzero(np.hypot(sig[:, 0], sig[:, 1]) >= 0.2)[0]
        out[name] = (math.sqrt(np.mean(sig[w, 0] ** 2)), math.sqrt(np.mean(sig[w, 1] ** 2)), t[above[-1] + 1])
    assert out["fuzzy"][0] < 0.9 * out["constant"][0], out
    assert out["fuzzy"][1] < 0.95 * out["constant"][1], out
    assert out["fuzzy"][2] >= out["constant"][2], out
    with pytest.raises(RuntimeError):
        simulate_continuous(LoopConfig(pose0=pose, C=1e-3, gains="linear"), t, rtol=1e-9, atol=1e-9)


def test_fig5cd_ekf_against_dead_reckoning_pose_error(runs: dict) -> None:
    """Figs. 5c,d, baseline the paper's "without EKF" case, encoder dead reckoning: with the
    EKF the true lateral error over [15, 20] s is smaller. Measured 1.34e-4 m against
    1.06e-3 m (over 50 noise seeds EKF / dead reckoning has median 0.53, see README);
    threshold: half."""
    ekf = _m(runs["car-fuzzy-ekf"], "true_rms_ey_steady")
    dr = _m(runs["car-fuzzy-noekf"], "true_rms_ey_steady")
    assert ekf < 0.5 * dr, (ekf, dr)


def test_fig8_p_hat_with_ekf_against_dead_reckoning(runs: dict) -> None:
    """Fig. 8, baseline dead reckoning: the paper shows p_hat varying less with the EKF. Here
    it is the other way round. Standard deviation of p_hat[1] over [5, 20] s: EKF 0.032,
    dead reckoning 1.2e-8 (raw sensors 0.033). The dead-reckoned pose is smooth, so the
    commands eta_c are smooth and p_hat (at C = 1e-3) stays put; the EKF passes the position
    noise through (its gain is about I, next test), the differentiated commands carry it
    and drive the adaptation. Asserted: the EKF's spread above 1000 times dead reckoning's
    (the measured ratio is 2.7e6), i.e. the paper's ordering is reversed here."""
    ekf = _m(runs["car-fuzzy-ekf"], "p_hat1_std_5_20")
    dr = _m(runs["car-fuzzy-noekf"], "p_hat1_std_5_20")
    assert ekf > 1e3 * dr, (ekf, dr)


def test_ekf_against_raw_sensors_and_the_steady_state_gain(runs: dict) -> None:
    """Not a figure of the paper: the EKF against feeding back the raw sensors, with the
    reason. With the printed Q = 0.1 I per step and R = 3e-5 I at T = 1e-4 s the steady
    Kalman gain is K = P- / (P- + r) with P- = q/2 + sqrt(q^2/4 + q r) (scalar Riccati
    equation, A = I at standstill): the gain from measurement to pose estimate is
    H K = 0.99970 I, the estimate is the measurement to 3e-4. Measured from the filter
    itself after 200 steps: the same to 1e-9 at the origin (where the chained-form H is
    orthogonal); at (x, y) = (1, 2) m the gain's eigenvalues are 0.99795 .. 0.99996
    (asserted within 2.5e-3). Hence EKF ~ raw: true lateral error over [15, 20] s
    1.34e-4 against 1.53e-4 m (over 50 seeds EKF / raw has median 0.998, 0.950 .. 1.075);
    asserted inside the band [0.8, 1.1] the 50 seeds span; p_hat varies slightly less with
    the EKF (0.0319 against 0.0330; less in all 50 seeds): asserted strictly less."""
    from fuzzycosim.controllers.car_ekf import ChainedEKF, measurement_jacobian

    q, r = 0.1, 3e-5
    p_minus = q / 2 + math.sqrt(q * q / 4 + q * r)
    k_ss = p_minus / (p_minus + r)
    assert k_ss == pytest.approx(0.99970, abs=1e-5)
    for pose, tol in (((0.0, 0.0, 0.3), 1e-9), ((1.0, 2.0, 0.3), 2.5e-3)):
        z = np.array(pose)
        ekf = ChainedEKF(z, np.diag([0.9, 0.7, 0.7]), q * np.eye(3), r * np.eye(3))
        for _ in range(200):
            ekf.step(0.0, 0.0, 1e-4, z)
        H = measurement_jacobian(ekf.x)
        gain = H @ ekf.P @ H.T / r  # d pose_hat / d z = H K, K = P+ H^T R^-1
        eig = np.linalg.eigvalsh(0.5 * (gain + gain.T))
        assert np.all(np.abs(eig - k_ss) < tol), (pose, eig)
    fe, raw = runs["car-fuzzy-ekf"], runs["car-fuzzy-raw"]
    ratio = _m(fe, "true_rms_ey_steady") / _m(raw, "true_rms_ey_steady")
    assert 0.8 < ratio < 1.1, ratio
    assert _m(fe, "p_hat1_std_5_20") < _m(raw, "p_hat1_std_5_20")


def test_theorems_1_2_ex_to_zero_needs_exact_starting_estimates(runs: dict) -> None:
    """Theorems 1-2 (ex -> 0), baseline the exact starting estimates: with the 80 %
    starting estimates of the kinematic (a, beta) and dynamic (p, theta) parameters and
    the printed gamma = 0.005, ex keeps an offset (the adaptation (41) is too slow to remove
    it in 20 s); started at the true values it goes to zero. True RMS ex over [15, 20] s,
    measured: 80 % 0.0988 m (fuzzy) and 0.0478 m (constant gains), exact 3.0e-3 m (fuzzy).
    Asserted: exact below 0.01 m and below a tenth of the 80 % case."""
    ex80 = _m(runs["car-fuzzy-ekf"], "true_rms_ex_steady")
    ex_exact = _m(runs["exact-start"], "true_rms_ex_steady")
    assert ex_exact < 0.01 and ex_exact < 0.1 * ex80, (ex_exact, ex80)
    assert _m(runs["car-const-ekf"], "true_rms_ex_steady") > 0.02  # the offset with (65) too


def test_car_runs_bounded(runs: dict) -> None:
    """Every co-simulated case stays bounded: torques below 1e4 N m (measured peak 6.8e3 N m
    with exact starting estimates, 3.0e3 fuzzy, 4.1e2 constant) and small steady errors."""
    for n, info in runs.items():
        assert _m(info, "max_abs_tau_r") < 1e4, n
        assert _m(info, "true_rms_ex_steady") < 0.2 and _m(info, "true_rms_ey_steady") < 0.01, n


def test_fig7_lateral_slip_is_compensated(tmp_path: Path) -> None:
    """Fig. 7, baseline the error just before each slip: a 0.1 m lateral slip at 5, 10 and
    15 s (scenario file) is not filtered out by the EKF (the estimate stays within 3 cm of
    the true y) and the loop compensates each one: the true lateral error jumps to about
    0.09 m and is below a third of that from 2 s after the slip on. Measured for each step:
    0.0005-0.0015 m before, 0.090-0.092 m right after, 0.0115-0.0117 m over [t + 2, t + 3] s."""
    import numpy as np

    from fuzzycosim.orchestrator.metrics import evaluate_signal
    from fuzzycosim.orchestrator.plots import read_results_csv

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


def test_paper_initial_pose_diverges_when_sampled(tmp_path: Path) -> None:
    """The printed initial pose (-30, 20, 5.68) with fuzzy gains and the EKF at the paper's
    T = 1e-4 s (kinematic law at 1 ms) leaves the plant's range: measured, wheel speeds
    past 1e4 rad/s at 0.167 s (with the guard lifted, torques past 1e9 N m at 0.177 s; with
    the kinematic law at 1e-4 s as well, at 0.264 s). No torque bound is involved
    (``tau_max`` = 1e9 N m by default)."""
    from fuzzycosim.orchestrator.errors import FMUError

    with pytest.raises(FMUError, match="diverged"):
        run_system("car-fuzzy-ekf-paper-pose", out_dir=tmp_path, stop=0.3, progress=False)
