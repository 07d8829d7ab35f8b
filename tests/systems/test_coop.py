"""Seed 000 Theorem 4 on the cooperative robots: the paper's claims, and Table 1."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fuzzycosim.app import run_system
from fuzzycosim.orchestrator.plots import read_results_csv
from fuzzycosim.systems.tables import seed000_rows

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory, fmu_dir: Path) -> dict[str, dict]:
    out = tmp_path_factory.mktemp("coop")
    info = {}
    for label, sets in (("kf1", {}), ("kf5", {"controller.kf": 5.0})):
        info[label] = run_system("coop-robots", out_dir=out / label, progress=False, sets=sets, plot=(label == "kf1"))
        info[label]["series"] = read_results_csv(out / label / "results.csv")
        info[label]["out"] = out / label
    return info


def _m(info: dict, key: str) -> float:
    return float(info["metrics"][key]["value"])


def test_motion_error_ultimately_bounded(runs: dict) -> None:
    """Theorem 4 (b): the pose error is ultimately bounded, the bound shrinking with the
    gains. RMS of each pose error over the last half (5-10 s) against the initial error
    (0.05 m / 0.05 rad): measured 6.2e-3 m, 2.8e-3 m, 1.0e-3 rad with the gains of LMI (39)
    from the Psi bounds of (37) (mismatch J(q1)^T (f - fd), halved Pm terms: K = 90.75 I,
    Pm = 217 I; the same to two digits with J(q1)^T f - J(q1d)^T fd and the printed Pm
    terms, K = 90.9 I, Pm = 176 I); it was 3.5e-4 m, 1.1e-3 m,
    4.3e-4 rad with the former bounds and kappa (Pm = 7.1e4 I, 400 times the proportional
    gain, at 47 times the peak torque). Threshold: 20 % of the initial error, a margin of
    1.6 over the largest component."""
    e0 = _m(runs["kf1"], "initial_motion_error")
    assert e0 == pytest.approx(0.05)
    for key in ("rms_em_x_last_half", "rms_em_y_last_half", "rms_em_phi_last_half"):
        assert _m(runs["kf1"], key) < 0.2 * e0, key


def test_internal_force_error_bounded(runs: dict) -> None:
    """After the transient (t >= 5 s) every internal-force error component stays below the
    40 N command: the squeeze is held."""
    s = runs["kf1"]["series"]
    late = s["time"] >= 5.0
    for i in range(1, 7):
        assert np.max(np.abs(s[f"controller.force_error[{i}]"][late])) < 40.0


def test_force_gain_lowers_residual_force_error_as_44_predicts(runs: dict) -> None:
    """(44): residual ~ eta1 / (eta1 + kf eta2). With eta1 = eta2 = 10, kf 1 -> 5 predicts a
    ratio of (10/60)/(10/20) = 1/3; measured 1.66 / 4.97 N = 0.334. Threshold: within 20 %."""
    r = _m(runs["kf5"], "rms_force_error_last_half") / _m(runs["kf1"], "rms_force_error_last_half")
    assert abs(r - 1.0 / 3.0) < 0.2 / 3.0, r


def test_theta_inside_bound_and_constraints_hold(runs: dict) -> None:
    s = runs["kf1"]["series"]
    assert np.all(s["controller.theta_norm"] ** 2 <= 1e4)  # theta_bar
    assert _m(runs["kf1"], "max_constraint_residual") <= 1e-9


def test_torques_finite_and_continuous(runs: dict) -> None:
    """Finite everywhere; once the initial transient has died out (t >= 3 s) no
    step-to-step jump above 1 N m (no chattering: the law is continuous). Peak joint torque
    over the run: measured 66.2 N m with kappa chosen for the smallest ||K Lam + Pm|| (3087 N m
    with the former Psi split and kappa = 8); asserted below 200 N m."""
    s = runs["kf1"]["series"]
    tau = np.stack([s[f"controller.tau[{i}]"] for i in range(1, 7)], axis=1)
    assert np.all(np.isfinite(tau))
    late = s["time"] >= 3.0
    assert np.max(np.abs(np.diff(tau[late], axis=0))) < 1.0
    assert np.max(np.abs(tau)) < 200.0


def test_plots(runs: dict) -> None:
    for f in ("object_path.png", "internal_force.png", "torques_theta.png"):
        assert (runs["kf1"]["out"] / f).stat().st_size > 10_000


def test_design_report(runs: dict) -> None:
    """LMI (39) was solved over the kappa grid; the chosen gains are positive definite and
    the chosen kappa has the smallest ||K Lam + Pm||_2 of the feasible ones (measured:
    kappa = 2^-2.5 = 0.177, 631 against 4386 at kappa = 1 and 2.6e5 at kappa = 8)."""
    rep = runs["kf1"]["design"]["report"]
    assert rep["kappa"] in rep["kappas_tried"]
    feasible = [v for v in rep["scores"] if v is not None]
    assert rep["scores"][rep["kappas_tried"].index(rep["kappa"])] == min(feasible)
    lam = np.array(rep["Lam"])
    assert np.linalg.norm(np.array(rep["K"]) @ lam + np.array(rep["Pm"]), 2) == pytest.approx(min(feasible))
    assert np.linalg.eigvalsh(np.array(rep["K"])).min() > 0
    assert np.linalg.eigvalsh(np.array(rep["Pm"])).min() > 0
    assert rep["min_eig"] > 0


def test_seed000_table() -> None:
    rows = {r["approximator"]: r for r in seed000_rows()}
    assert (rows["Mamdani SFA"]["rules"], rows["Mamdani SFA"]["tuning parameters"]) == (32768, 294912)
    assert (rows["Mamdani FFA"]["rules"], rows["Mamdani FFA"]["tuning parameters"]) == (512, 4608)
    assert (rows["TS FFA"]["rules"], rows["TS FFA"]["tuning parameters"]) == (8, 720)


def test_internal_force_is_the_multiplier_of_the_transformed_model_21(runs: dict) -> None:
    """Seed 000 (21) after the transformation has lambda_g = lambda_I, the part of the
    constraint multiplier in Z = {A1^T lambda_I = 0}, with the motion-inducing part lambda_M
    = (A1^T)^+ tau_g1 in the range of A1: the orthogonal split, which is what the plant
    reports (lambda_I = (I - P) lambda, P the projection on range(A1)) and the controller
    feeds back. Checked along the run: A1^T lambda_I = 0 and lambda - lambda_I in range(A1)
    to 1e-9 N. The two differ by lambda_M: RMS ||lambda - lambda_I|| over [5, 10] s is
    6.9 N, mostly the object's weight carried by the arms (4.87 N per arm along y against
    mo g / 2 = 4.9 N); feeding back the whole multiplier would make the force loop fight
    the weight (RMS ||lambda_gd - lambda|| 10.8 N against ||lambda_gd - lambda_I|| 8.4 N)."""
    from fuzzycosim.fmus.cooperative_robots.dynamics import A1, CoopParams

    s = runs["kf1"]["series"]
    late = s["time"] >= 5.0
    lam = np.stack([s[f"plant.lambda_c[{i}]"] for i in range(1, 7)], axis=1)
    lam_i = np.stack([s[f"plant.lambda_I[{i}]"] for i in range(1, 7)], axis=1)
    p = CoopParams()
    for k in range(0, len(s["time"]), 50):
        a1 = A1(float(s["plant.q1[3]"][k]), p)
        assert np.max(np.abs(a1.T @ lam_i[k])) < 1e-9
        resid = (lam[k] - lam_i[k]) - a1 @ np.linalg.lstsq(a1, lam[k] - lam_i[k], rcond=None)[0]
        assert np.max(np.abs(resid)) < 1e-9
    lam_m = np.sqrt(np.mean(np.sum((lam - lam_i)[late] ** 2, axis=1)))
    assert 4.0 < lam_m < 10.0, lam_m
