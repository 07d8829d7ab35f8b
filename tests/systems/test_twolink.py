"""Seed 001 Example 2 and seed 000 Theorems 1-3 on the two-link arm: the papers' claims."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fuzzycosim.app import run_system
from fuzzycosim.fmus.two_link_arm.dynamics import ArmParams, mass_matrix
from fuzzycosim.orchestrator.plots import read_results_csv

pytestmark = pytest.mark.slow

NAMES = ["twolink-fb", "twolink-ffb", "twolink-tsffa-thm1", "twolink-tsffa-thm2", "twolink-tsffa-thm3"]


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory, fmu_dir: Path) -> dict[str, dict]:
    """The five scenarios, 20 s each, through the CLI's run function (FFB with its plots)."""
    out = tmp_path_factory.mktemp("twolink")
    info = {}
    for name in NAMES:
        info[name] = run_system(name, out_dir=out / name, progress=False, plot=(name == "twolink-ffb"))
        info[name]["out"] = out / name
        info[name]["series"] = read_results_csv(out / name / "results.csv")
    return info


def _m(info: dict, key: str) -> float:
    return float(info["metrics"][key]["value"])


def test_ffb_tracks_better_than_fb_on_both_links(runs: dict) -> None:
    """Seed 001 Fig. 9: the FB baseline (81 rules) leaves larger errors than FFB (3 rules).

    Metric: RMS of e_i over [10 s, 20 s]. Measured: FFB 6.7e-3 / 2.5e-2 rad, FB 2.7e-2 /
    3.6e-2 rad (ratios 0.25 and 0.70). The runs are deterministic (seeded noise), so
    the threshold 0.9 only needs a margin against "equal": 10 % below parity.
    """
    for link in (1, 2):
        ffb = _m(runs["twolink-ffb"], f"rms_error_q{link}")
        fb = _m(runs["twolink-fb"], f"rms_error_q{link}")
        assert ffb < 0.9 * fb, (link, ffb, fb)


@pytest.mark.parametrize("name", ["twolink-ffb", "twolink-fb"])
def test_g_hat_stays_positive_and_parameters_bounded(name: str, runs: dict) -> None:
    """Seed 001 Fig. 7b: lambda_min(G_hat(t)) > 0 for the whole run (and >= g_min = 0.1);
    tr(theta^T theta) stays inside the projection bounds (theta_bar_f = theta_bar_g = 1e4)."""
    s = runs[name]["series"]
    assert np.all(s["controller.g_hat_min_eig"] >= 0.1 - 1e-12)
    assert np.all(s["controller.theta_f_norm"] ** 2 <= 1e4)
    assert np.all(s["controller.theta_g_norm"] ** 2 <= 1e4)


@pytest.mark.parametrize("name", NAMES)
def test_bounded(name: str, runs: dict) -> None:
    """Every loop stays bounded: |q - qd| < 1 rad after the 1 s transient, |tau| < 200 N m."""
    s = runs[name]["series"]
    t = s["time"]
    for i in (1, 2):
        assert np.max(np.abs(s[f"controller.e[{i}]"][t >= 1.0])) < 1.0
        assert np.max(np.abs(s[f"controller.u[{i}]"])) < 200.0
    if name.startswith("twolink-tsffa"):
        assert np.all(s["controller.theta_norm"] ** 2 <= 1e4)


def _wa(info: dict) -> tuple[np.ndarray, np.ndarray]:
    """``wa = M s' + 1/2 M' s + K s + u_damp + u_robust`` (N m) from the recorded true
    signals: everything the error dynamics of (11)-(12) leave to the robust terms."""
    rep = info["design"]["report"]
    K, Lam = np.array(rep["K"]), np.array(rep["Lam"])
    s = info["series"]
    t = s["time"]
    q = np.stack([s["plant.q_true[1]"], s["plant.q_true[2]"]], axis=1)
    qdot = np.stack([s["plant.q_dot_true[1]"], s["plant.q_dot_true[2]"]], axis=1)
    e = np.stack([s["reference.y[1]"], s["reference.y[2]"]], axis=1) - q
    sv = (np.stack([s["reference.dy[1]"], s["reference.dy[2]"]], axis=1) - qdot) + e @ Lam.T
    M = np.array([mass_matrix(qq, ArmParams()) for qq in q])
    w = (np.einsum("nij,nj->ni", M, np.gradient(sv, t, axis=0))
         + 0.5 * np.einsum("nij,nj->ni", np.gradient(M, t, axis=0), sv) + sv @ K.T)
    for part in ("u_damp", "u_robust"):
        w = w + np.stack([s[f"controller.{part}[1]"], s[f"controller.{part}[2]"]], axis=1)
    return t, w


def test_theorem3_eta_covers_the_bound_the_theorem_names(runs: dict) -> None:
    """Seed 000 Theorem 3 needs eta >= sup |wa_i| with wa = W_uf - w (its proof:
    s^T wa - eta sum |s_i| <= 0): the best (minimax) TS FFA approximation error of the
    feed-forward torque u_f(qd) plus the friction, here at the actual q' of Theorem 1's run
    over [1, 20] s (``theorem3_wa_bound``). Measured: 4.98 / 3.22 N m (W_uf alone 2.09 /
    0.22, friction 3.06 / 3.12). The scenario's eta = 5.5 N m is 1.1 x the larger.

    The former eta = 37 N m was 1.1 x the sup of the whole residual of the error dynamics
    along that run (33.5 / 10.0 N m over [1, 20] s), which includes the adapted
    Yd Theta~ chi_bar that the proof handles through V, not through eta; that residual is
    still asserted above 25 N m, so the two are not confused again."""
    from fuzzycosim.orchestrator.loader import load_system
    from fuzzycosim.systems.designs import theorem3_wa_bound

    s = runs["twolink-tsffa-thm1"]["series"]
    late = s["time"] >= 1.0
    qdot = np.stack([s["plant.q_dot_true[1]"], s["plant.q_dot_true[2]"]], axis=1)[late]
    bound = theorem3_wa_bound(times=s["time"][late], q_dot=qdot)
    np.testing.assert_allclose(bound["sup_wa"], [4.98, 3.22], atol=0.05)
    eta = float(load_system("twolink-tsffa-thm3").components["controller"].parameters["eta"])
    assert bound["sup_wa"].max() <= eta <= 1.15 * bound["sup_wa"].max(), (eta, bound["sup_wa"])
    t, wa = _wa(runs["twolink-tsffa-thm1"])
    assert np.abs(wa[t >= 1.0]).max() > 25.0


def test_theorem3_against_theorem1_and_its_chattering(runs: dict) -> None:
    """Seed 000 Theorem 3 (sign term (20), eta = 5.5 N m from the bound the theorem names)
    against Theorem 1 (baseline, no sign term), with the chattering of the sampled sign term.

    Final RMS error over [18, 20] s: Theorem 1 2.02e-2 / 5.6e-3 rad, Theorem 3 1.73e-2 /
    2.34e-3 rad (with the former eta = 37 N m: 6.6e-3 / 6.0e-3). Sampled at 1 ms with
    measurement noise on s, sign(s) switches 21.6 and 596 times per second over [10, 20] s
    (Theorem 1: 5.4 and 41.5; eta = 37: 499 and 961), and the torque steps from one sample
    to the next are 1.92 / 8.71 N m RMS (Theorem 1: 0.82 / 0.26; eta = 37: 53 / 74).
    Asserted: both final errors below Theorem 1's (joint 1 by 5 %, joint 2 by 40 %); sign
    switches above 3 times Theorem 1's on both joints; torque steps above twice Theorem 1's
    and below 20 N m RMS (the eta = 37 chattering was 53 / 74)."""
    t1, t3 = runs["twolink-tsffa-thm1"], runs["twolink-tsffa-thm3"]
    assert _m(t3, "final_rms_error_q1") < 0.95 * _m(t1, "final_rms_error_q1")
    assert _m(t3, "final_rms_error_q2") < 0.6 * _m(t1, "final_rms_error_q2")
    stats = {}
    for name, info in (("thm1", t1), ("thm3", t3)):
        s = info["series"]
        late = s["time"] >= 10.0
        sv = np.stack([s["controller.s[1]"], s["controller.s[2]"]], axis=1)[late]
        u = np.stack([s["controller.u[1]"], s["controller.u[2]"]], axis=1)[late]
        stats[name] = ((np.diff(np.sign(sv), axis=0) != 0).sum(axis=0) / 10.0,
                       np.sqrt(np.mean(np.diff(u, axis=0) ** 2, axis=0)))
    assert np.all(stats["thm3"][0] > 3 * stats["thm1"][0]), stats
    assert np.all(stats["thm3"][1] > 2 * stats["thm1"][1]), stats
    assert np.all(stats["thm3"][1] < 20.0), stats


@pytest.mark.parametrize("name", ["twolink-ffb", "twolink-tsffa-thm1"])
def test_hinf_criterion_along_the_run(name: str, runs: dict) -> None:
    """The H-infinity criterion (seed 001 (28), seed 000 (16)) from the recorded signals:

        V(T) + int_0^T eo^T Q eo dt <= V(0) + (1 / rho1^2) int_0^T ||w||^2 dt,

    with the true errors e = qd - q, s = e' + Lam e, V = 1/2 e^T P e + 1/2 s^T M(q) s
    (P, K, Lam, Q, rho1 of the stored LMI design) and w = M s' + 1/2 M' s + K s, the whole
    residual the gain K must reject (fuzzy approximation error, mismatch, friction,
    damper, noise). It follows from the design LMI, which implies
    [[-P Lam, P/2], [P/2, -K + (rho1^2/4) I]] + Q <= 0 (c(rho1) = rho1^2/4: the papers'
    attenuation level 1/rho1, see controllers/lmi.py).
    """
    info = runs[name]
    rep = info["design"]["report"]
    P, K, Lam, Q = (np.array(rep[k]) for k in ("P", "K", "Lam", "Q"))
    rho1 = float(rep["rho1"])
    s = info["series"]
    t = s["time"]
    q = np.stack([s["plant.q_true[1]"], s["plant.q_true[2]"]], axis=1)
    qdot = np.stack([s["plant.q_dot_true[1]"], s["plant.q_dot_true[2]"]], axis=1)
    qd = np.stack([s["reference.y[1]"], s["reference.y[2]"]], axis=1)
    qd_dot = np.stack([s["reference.dy[1]"], s["reference.dy[2]"]], axis=1)
    e = qd - q
    sv = (qd_dot - qdot) + e @ Lam.T
    a = ArmParams()
    M = np.array([mass_matrix(qq, a) for qq in q])
    s_dot = np.gradient(sv, t, axis=0)
    M_dot = np.gradient(M, t, axis=0)
    w = np.einsum("nij,nj->ni", M, s_dot) + 0.5 * np.einsum("nij,nj->ni", M_dot, sv) + sv @ K.T
    V = 0.5 * np.einsum("ni,ij,nj->n", e, P, e) + 0.5 * np.einsum("ni,nij,nj->n", sv, M, sv)
    eo = np.concatenate([e, sv], axis=1)
    lhs = V[-1] + np.trapezoid(np.einsum("ni,ij,nj->n", eo, Q, eo), t)
    rhs = V[0] + rho1 ** -2 * np.trapezoid(np.sum(w * w, axis=1), t)
    assert lhs <= rhs, (lhs, rhs)
    assert V[0] > 0 and lhs > 0


def test_plots_written(runs: dict) -> None:
    """Figs. 5-9 style PNGs of the FFB run (Fig. 9 overlays the FB errors)."""
    out = runs["twolink-ffb"]["out"]
    for f in ("fig5_positions.png", "fig6_velocities.png", "fig7_torques_gmin.png",
              "fig8_control_split.png", "fig9_ffb_vs_fb.png"):
        assert (out / f).stat().st_size > 10_000, f


def test_robustness_pm15_percent(tmp_path: Path) -> None:
    """20 runs of the FFB loop with p1..p5, Fv, Fc, Fs drawn within +-15 % (10 s each):
    all succeed and stay bounded; the spread of the RMS error is reported in
    robustness.json (and printed with -s)."""
    from fuzzycosim.systems.robustness import robustness_study

    res = robustness_study("twolink-ffb", tmp_path, n_runs=20, stop=10.0)
    assert res["succeeded"] == 20, [r.get("error") for r in res["runs"] if r["status"] != "ok"]
    for r in res["runs"]:
        assert r["metrics"]["max_abs_tau1"] < 200.0 and r["metrics"]["max_abs_tau2"] < 200.0
    spread = res["summary"]
    keys = ("rms_error_q1_second_half", "rms_error_q2_second_half")
    print("robustness (RMS over [5, 10] s, rad):", {k: spread[k] for k in keys})
    for k in keys:
        assert spread[k]["max"] < 0.2  # bounded tracking: far below the 1 rad amplitude
    assert (tmp_path / "robustness.json").exists()
