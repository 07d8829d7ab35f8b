"""H-infinity gain LMI (reconstructed; structure of seed 000 (15), seed 001 (27))."""

import json

import cvxpy as cp
import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from fuzzycosim.controllers import (
    DesignError,
    HinfDesign,
    ParameterError,
    design_hinf_gain,
    estimate_mismatch_bound,
    lmi_matrix,
    sample_mismatch_jacobians,
)

PSI_EXAMPLE = np.array([[65.0, 11.0], [11.0, 2.0]])


def scalar_delta(lam: float):
    """Mismatch of x'' = -2 sin x + 1.5 u in M form (M = 1/1.5, F = -2 sin(x)/1.5)."""

    def delta(x, xdot, xd, xd_dot, xd_ddot):
        mm = 1.0 / 1.5
        e_dot = xd_dot - xdot
        return mm * (xd_ddot + lam * e_dot) + 2 * np.sin(x) / 1.5 - (
            mm * xd_ddot + 2 * np.sin(xd) / 1.5
        )

    return delta


def scalar_samples(n: int = 40) -> np.ndarray:
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.stack([0.1 * np.sin(t), 0.1 * np.cos(t), -0.1 * np.sin(t)], axis=1)[:, :, None]


def assert_valid(design: HinfDesign) -> None:
    n = lmi_matrix(design.K, design.P, design.Lam, design.rho1, design.Q, design.Psi_e)
    assert np.linalg.eigvalsh(n).max() < 0
    assert design.max_eig < 0
    assert np.linalg.eigvalsh(design.K).min() > 0
    assert np.linalg.eigvalsh(design.P).min() > 0
    np.testing.assert_allclose(design.K, design.K.T)


def test_jacobians_match_analytic() -> None:
    lam = 2.0
    samples = scalar_samples()
    J = sample_mismatch_jacobians(scalar_delta(lam), np.array([[lam]]), samples)
    assert J.shape == (40, 1, 2)
    mm = 1 / 1.5
    xd = samples[:, 0, 0]
    # Delta = M Lam (s - Lam e) + (2/1.5)(sin(xd - e) - sin xd)
    np.testing.assert_allclose(J[:, 0, 0], -mm * lam**2 - (2 / 1.5) * np.cos(xd), atol=1e-7)
    np.testing.assert_allclose(J[:, 0, 1], mm * lam, atol=1e-7)


def test_mismatch_bound_dominates_samples() -> None:
    rng = np.random.default_rng(5)
    J = rng.standard_normal((300, 2, 4))
    psi = estimate_mismatch_bound(J, margin=1.0)
    assert psi.shape == (4, 4)
    np.testing.assert_allclose(psi, psi.T)
    norms = np.linalg.norm(J, ord=2, axis=(1, 2))
    kept = J[np.argsort(norms)[-200:]]
    for L in kept:
        assert np.linalg.eigvalsh(psi - L.T @ L).min() >= -1e-9
    psi11 = estimate_mismatch_bound(J[:5], margin=1.1)
    psi10 = estimate_mismatch_bound(J[:5], margin=1.0)
    np.testing.assert_allclose(psi11, 1.1 * psi10, rtol=1e-6, atol=1e-8)


def test_design_m1_from_sampled_psi() -> None:
    lam = np.array([[2.0]])
    J = sample_mismatch_jacobians(scalar_delta(2.0), lam, scalar_samples())
    psi = estimate_mismatch_bound(J)
    d = design_hinf_gain(lam, 0.5, 0.1 * np.eye(2), psi)
    assert_valid(d)
    assert d.c_rho == pytest.approx(0.5 ** 2 / 4)
    json.dumps(d.to_dict())


def test_design_m1_example_matches_closed_form() -> None:
    """For m = 1 the optimum follows from a Schur complement in one variable P.

    N + Q = [[-2P + 32.6, P/2 + 5.5], [P/2 + 5.5, -K + k0]] for Lam = 2, rho1 = 0.5,
    Q = 0.1 I, Psi_e = [[65, 11], [11, 2]], with k0 = c(rho1) + 1/2 + Psi_ss/2 + Q_ss
    = 0.0625 + 0.5 + 1 + 0.1 = 1.6625 (c(rho1) = rho1^2/4, the papers' level 1/rho1);
    minimal K(P) = k0 + (P/2 + 5.5)^2/(2P - 32.6).
    """
    d = design_hinf_gain(np.array([[2.0]]), 0.5, 0.1 * np.eye(2), PSI_EXAMPLE)
    assert_valid(d)

    def cost(p: float) -> float:
        return 1.6625 + (p / 2 + 5.5) ** 2 / (2 * p - 32.6) + 1e-3 * p

    res = minimize_scalar(cost, bounds=(16.31, 500), method="bounded", options={"xatol": 1e-10})
    k_opt = cost(res.x) - 1e-3 * res.x
    assert d.K[0, 0] == pytest.approx(k_opt, rel=1e-4)
    assert d.K[0, 0] == pytest.approx(15.31, abs=0.01)


def test_design_m2_feasible() -> None:
    rng = np.random.default_rng(2)
    L = rng.standard_normal((30, 2, 4))
    psi = estimate_mismatch_bound(L)
    lam = np.array([[3.0, 0.5], [0.5, 2.0]])
    d = design_hinf_gain(lam, 0.5, 0.1 * np.eye(4), psi)
    assert d.K.shape == (2, 2) and d.P.shape == (2, 2)
    assert_valid(d)


def test_design_with_scs() -> None:
    d = design_hinf_gain(np.array([[2.0]]), 0.5, 0.1 * np.eye(2), PSI_EXAMPLE, solver="SCS")
    assert_valid(d)
    assert d.solver == "SCS"


def test_infeasible_with_gain_limit_raises_design_error() -> None:
    """Genuinely infeasible: the s-s block needs K > c(rho1) + 1/2 + ... = 50.1 > k_max
    (rho1 = 14: c = 14^2/4 = 49)."""
    with pytest.raises(DesignError, match="infeasible for rho1=14"):
        design_hinf_gain(np.array([[2.0]]), 14.0, 0.1 * np.eye(2), np.eye(2), k_max=10.0)


def test_solver_failure_status_raises_design_error(monkeypatch: pytest.MonkeyPatch) -> None:
    """Without a gain limit the LMI is always feasible for Hurwitz -Lam (K only enters the
    s-s block), so a failed solve is simulated by monkeypatching ``Problem.solve`` to
    report status 'solver_error' for every solver."""

    def fake_solve(self: cp.Problem, *args: object, **kwargs: object) -> None:
        self._status = "solver_error"

    monkeypatch.setattr(cp.Problem, "solve", fake_solve)
    with pytest.raises(DesignError, match="not solved"):
        design_hinf_gain(np.array([[2.0]]), 0.5, 0.1 * np.eye(2), PSI_EXAMPLE)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"Lam": np.array([[-1.0]])}, "Lam"),
        ({"rho1": 0.0}, "rho1"),
        ({"Q": np.array([[1.0, 5.0], [5.0, 1.0]])}, "Q"),
        ({"Q": np.eye(3)}, "Q"),
        ({"Psi_e": -np.eye(2)}, "Psi_e"),
        ({"Psi_e": np.array([[1.0, 1.0], [0.0, 1.0]])}, "Psi_e"),
    ],
)
def test_design_validation(kwargs: dict, name: str) -> None:
    args = {"Lam": np.array([[2.0]]), "rho1": 0.5, "Q": 0.1 * np.eye(2), "Psi_e": PSI_EXAMPLE}
    args.update(kwargs)
    with pytest.raises(ParameterError, match=name):
        design_hinf_gain(args["Lam"], args["rho1"], args["Q"], args["Psi_e"])
