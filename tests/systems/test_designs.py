"""Gain designs of the scenarios against solves written out here (not the project's LMI code).

Pendulum (seed 001 Example 1, H-infinity LMI (27) in the structure of seed 000 (15)):
the plant ``x1'' = f + g u + d`` divided by ``g`` is ``M x1'' = F + u + w`` with
``M = 1/g`` and ``F = +f/g``; the mismatch Jacobians are taken by central differences of
the cart-pole expressions written out below, ``Psi_e`` by its own SDP, and ``K``, ``P``
from the Schur complement of the 2x2 LMI minimised over ``P`` (scipy), no cvxpy LMI.
"""

from __future__ import annotations

import math

import cvxpy as cp
import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from fuzzycosim.systems.designs import pendulum_hinf

MC, MP, L, G = 1.0, 0.1, 0.5, 9.8
LAM, RHO1, Q = 2.0, 0.5, 0.1
AMP, OMEGA, N_SAMPLES = math.pi / 30, 1.0, 64


def _m_and_f(x1: float, x2: float) -> tuple[float, float]:
    """Cart-pole ``x1'' = f + g u`` written out; returns ``M = 1/g``, ``F = +f/g``."""
    mt = MC + MP
    den = L * (4.0 / 3.0 - MP * math.cos(x1) ** 2 / mt)
    f = (G * math.sin(x1) - MP * L * x2 ** 2 * math.cos(x1) * math.sin(x1) / mt) / den
    g = (math.cos(x1) / mt) / den
    return 1.0 / g, f / g


def _pendulum_jacobians() -> np.ndarray:
    """dDelta/d[e, s] at eo = 0 along xd = A sin t, shape (N, 1, 2), central
    differences with step 1e-5 on the expressions above."""

    def delta(e: float, s: float, xd: float, xd1: float, xd2: float) -> float:
        # x = xd - e, x' = xd' - (s - Lam e), e' = s - Lam e
        M, F = _m_and_f(xd - e, xd1 - (s - LAM * e))
        Md, Fd = _m_and_f(xd, xd1)
        return M * (xd2 + LAM * (s - LAM * e)) - F - (Md * xd2 - Fd)

    h = 1e-5
    t = np.linspace(0.0, 2 * np.pi / OMEGA, N_SAMPLES, endpoint=False)
    out = []
    for ti in t:
        ref = (AMP * math.sin(OMEGA * ti), AMP * OMEGA * math.cos(OMEGA * ti),
               -AMP * OMEGA ** 2 * math.sin(OMEGA * ti))
        de = (delta(h, 0.0, *ref) - delta(-h, 0.0, *ref)) / (2 * h)
        ds = (delta(0.0, h, *ref) - delta(0.0, -h, *ref)) / (2 * h)
        out.append([[de, ds]])
    return np.array(out)


def _psi_e(jac: np.ndarray) -> np.ndarray:
    psi = cp.Variable((2, 2), symmetric=True)
    cons = [psi >> L_.T @ L_ for L_ in jac]
    cp.Problem(cp.Minimize(cp.trace(psi)), cons).solve(solver="CLARABEL")
    return 1.1 * psi.value


def _k_p(psi: np.ndarray) -> tuple[float, float]:
    """Smallest K + 1e-3 P with N + Q < 0 for m = 1 (Schur complement on the e-e entry).

    ``N + Q = [[a, b], [b, d - K]]``, ``a = -P Lam + psi11/2 + q``, ``b = (P + psi12)/2``,
    ``d = rho1^2/4 + 1/2 + psi22/2 + q``; negative definite iff ``a < 0`` and
    ``K > d + b^2 / (-a)``.
    """
    d = RHO1 ** 2 / 4 + 0.5 + psi[1, 1] / 2 + Q
    p_min = (psi[0, 0] / 2 + Q) / LAM

    def k_of(p: float) -> float:
        return d + (0.5 * (p + psi[0, 1])) ** 2 / (p * LAM - psi[0, 0] / 2 - Q)

    res = minimize_scalar(lambda p: k_of(p) + 1e-3 * p, bounds=(p_min * (1 + 1e-9), 1e4),
                          method="bounded", options={"xatol": 1e-10})
    return k_of(res.x), float(res.x)


@pytest.fixture(scope="module")
def pendulum_design() -> dict:
    return pendulum_hinf({"Lam": LAM, "rho1": RHO1, "Q": Q, "amplitude": AMP, "omega": OMEGA,
                          "n_samples": N_SAMPLES}, {"mc": MC, "m": MP, "l": L, "g": G})["report"]


def test_pendulum_mismatch_bound_m_form_plus_f_over_g(pendulum_design: dict) -> None:
    """Seed 001 (27): Psi_e of the mismatch with F = +f/g (u = M x'' - f/g).

    Independent: [[73.19, 12.34], [12.34, 2.085]]; with the former sign F = -f/g the
    design gave [[204.7, -20.6], [-20.6, 2.08]].
    """
    psi = _psi_e(_pendulum_jacobians())
    np.testing.assert_allclose(pendulum_design["Psi_e"], psi, rtol=2e-3, atol=1e-3)
    np.testing.assert_allclose(psi, [[73.19, 12.34], [12.34, 2.085]], rtol=2e-3)


def test_pendulum_gain_k_and_p_against_schur_solve(pendulum_design: dict) -> None:
    """Seed 001 (27) / seed 000 (15), m = 1: K = 17.049, P = 48.92 (before: 16.996, 81.68)."""
    k, p = _k_p(_psi_e(_pendulum_jacobians()))
    assert pendulum_design["K"][0][0] == pytest.approx(k, rel=1e-3)
    assert pendulum_design["P"][0][0] == pytest.approx(p, rel=1e-2)
    assert k == pytest.approx(17.049, abs=5e-3)
    assert p == pytest.approx(48.92, abs=0.1)


# --- seed 000 Theorem 4, LMI (39) on the cooperative robots --------------------------------

COOP = {"Lam": 5.0, "rho": 1.0, "Q": 1.0}


@pytest.fixture(scope="module")
def coop_designs() -> dict[float, dict]:
    from fuzzycosim.systems.designs import coop_motion_force

    return {w: coop_motion_force(dict(COOP, pm_weight=w), {})["report"] for w in (0.5, 1.0)}


def _lmi39_halved(K: np.ndarray, Pm: np.ndarray, kappa: float, rep: dict) -> np.ndarray:
    """(39) with the Pm terms of V' = ... - 1/2 em^T (Lam^T Pm + Pm Lam) em, written out:
    [[Lam Ka Lam + Kp' - Q11, Lam Ka, kappa R/sqrt 2], [Ka Lam, Ka - Q22, 0], [., 0, I]],
    Kp' = 1/2 (Lam Pm + Pm Lam) - Psi_e, R R = Psi_J (the Schur form of the
    (kappa^2/2) Psi_J of Upsilon in (41))."""
    lam, eye, z = COOP["Lam"] * np.eye(3), np.eye(3), np.zeros((3, 3))
    Ka = K - (COOP["rho"] ** 2 / 4 + 1 / (2 * kappa ** 2)) * eye - np.array(rep["Psi_s"])
    kp = 0.5 * (lam @ Pm + Pm @ lam) - np.array(rep["Psi_e"])
    r = np.sqrt(np.diag(rep["Psi_J"])) * eye  # Psi_J = psi_J I here
    np.testing.assert_allclose(r @ r, rep["Psi_J"])
    q = COOP["Q"] * eye
    c = kappa * r / math.sqrt(2)
    return np.block([[lam @ Ka @ lam + kp - q, lam @ Ka, c], [Ka @ lam, Ka - q, z], [c, z, eye]])


def test_coop_mismatch_35_is_j_of_q1_times_f_minus_fd(coop_designs: dict) -> None:
    """(35)-(37): the mismatch is J(q1)^T (f - fd), f with the Coriolis term times qa'.

    max ||Le|| over the samples 202.55 (the former J(q1)^T f - J(q1d)^T fd: 268.2, below
    recomputed from the plant's matrices); ||Ls|| 66.76.
    """
    from fuzzycosim.controllers import sample_mismatch_jacobians
    from fuzzycosim.fmus.cooperative_robots.dynamics import CoopParams, state_of

    rep = coop_designs[0.5]
    assert rep["max_norm_Le"] == pytest.approx(202.55, abs=0.05)
    assert rep["max_norm_Ls"] == pytest.approx(66.76, abs=0.05)
    p, lam = CoopParams(), COOP["Lam"] * np.eye(3)

    def former(x, xdot, xd, xd_dot, xd_ddot):  # noqa: ANN001, ANN202
        def red(x, xdot, acc):  # noqa: ANN001, ANN202
            c = state_of(x, xdot, p)
            return c.J.T @ (c.M @ (c.J @ acc + c.Jdot_q1d) + c.C @ (c.J @ xdot) + c.gv)
        return red(x, xdot, xd_ddot + lam @ (xd_dot - xdot)) - red(xd, xd_dot, xd_ddot)

    t = np.linspace(0.0, 2 * np.pi, 24, endpoint=False)
    qd = np.stack([1 + 0.25 * np.cos(t), 1 + 0.25 * np.sin(t), 0.25 + 0 * t], axis=1)
    qd1 = np.stack([-0.25 * np.sin(t), 0.25 * np.cos(t), 0 * t], axis=1)
    qd2 = np.stack([-0.25 * np.cos(t), -0.25 * np.sin(t), 0 * t], axis=1)
    jac = sample_mismatch_jacobians(former, lam, np.stack([qd, qd1, qd2], axis=1))
    assert max(np.linalg.norm(L[:, :3], 2) for L in jac) == pytest.approx(268.2, abs=0.1)


def test_coop_lmi39_printed_and_halved_pm(coop_designs: dict) -> None:
    """LMI (39) read two ways (kappa of the smallest ||K Lam + Pm||, 0.177 in both).

    As printed (Lam^T Pm + Pm Lam): K 90.73 I, Pm 123.1 I. With V containing
    1/2 em^T Pm em and tau_a = Pm em of (38) (the run's reading): K 90.75 I, Pm 216.9 I.
    The printed reading's gains fail the halved inequality (min eigenvalue -0.27); the
    run's gains satisfy it, checked on the matrix written out here.
    """
    printed, halved = coop_designs[1.0], coop_designs[0.5]
    for rep, k, pm in ((printed, 90.73, 123.1), (halved, 90.75, 216.9)):
        assert rep["kappa"] == pytest.approx(2 ** -2.5)
        np.testing.assert_allclose(np.diag(rep["K"]), k, atol=0.05)
        np.testing.assert_allclose(np.diag(rep["Pm"]), pm, atol=0.2)
    for rep, ok in ((halved, True), (printed, False)):
        lhs = _lmi39_halved(np.array(rep["K"]), np.array(rep["Pm"]), rep["kappa"], halved)
        w = np.linalg.eigvalsh(0.5 * (lhs + lhs.T)).min()
        assert (w > -1e-6) == ok, w
    lhs = _lmi39_halved(np.array(printed["K"]), np.array(printed["Pm"]), printed["kappa"], halved)
    assert np.linalg.eigvalsh(0.5 * (lhs + lhs.T)).min() == pytest.approx(-0.27, abs=0.02)
