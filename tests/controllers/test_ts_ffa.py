"""TS FFA controller of seed 000 (Theorems 1-3, update law (10))."""

from __future__ import annotations

import numpy as np
import pytest

from fuzzycosim.controllers import (
    ControllerError,
    DiagonalRuleBase,
    GaussianPartition,
    ParameterError,
    TSFFAConfig,
    TSFFAController,
    chi_bar,
)

SETS = GaussianPartition((-1.0, 0.0, 1.0), 0.5)


def make(theorem: int = 1, **kw: float) -> TSFFAController:
    cfg = TSFFAConfig(m=2, Lam=3.0 * np.eye(2), K=10.0 * np.eye(2), theorem=theorem, **kw)
    return TSFFAController(cfg, DiagonalRuleBase([SETS, SETS]))


def args(k: int) -> tuple[np.ndarray, ...]:
    t = 0.01 * k
    return (np.array([np.sin(t), np.cos(t)]), np.array([np.cos(t), -np.sin(t)]),
            np.array([-np.sin(t), -np.cos(t)]), np.array([0.9 * np.sin(t), np.cos(t) + 0.05]),
            np.array([np.cos(t), -0.9 * np.sin(t)]))


def test_sizes_and_chi_bar() -> None:
    c = make()
    assert c.n_parameters == 2 * 3 * 7  # m r (3m + 1) = 42 (Theta 6 x 7)
    assert c.theta.shape == (6, 7)
    np.testing.assert_array_equal(chi_bar(np.ones(2), 2 * np.ones(2), 3 * np.ones(2)),
                                  [1, 1, 1, 2, 2, 3, 3])


def test_control_parts_per_theorem() -> None:
    """u = u_ff + K s + damper + (Theorem 2: (rho2^2/2) chi^T chi xi^T xi s; 3: eta sign(s))."""
    for th in (1, 2, 3):
        c = make(th, eta=2.0, rho2=0.7)
        out = c.control(*args(3))
        np.testing.assert_allclose(out.u, out.u_ff + out.u_hinf + out.u_damp + out.u_robust)
        cb = chi_bar(*args(3)[:3])
        if th == 1:
            np.testing.assert_array_equal(out.u_robust, 0.0)
        elif th == 2:
            np.testing.assert_allclose(out.u_robust, 0.5 * 0.49 * (cb @ cb) * (out.xi @ out.xi) * out.s)
        else:
            np.testing.assert_allclose(out.u_robust, 2.0 * np.sign(out.s))
    c = make(3, eta=2.0, phi=0.1)
    out = c.control(*args(3))
    np.testing.assert_allclose(out.u_robust, 2.0 * np.clip(out.s / 0.1, -1, 1))


def test_update_law_direction_and_projection_bound() -> None:
    """Theta' = gamma Yd^T s chi_bar^T inside the ball; tr(Theta^T Theta) <= theta_bar always."""
    c = make(gamma=5.0)
    out = c.control(*args(0))
    c.adapt(1e-3)
    expected = 5.0 * 1e-3 * np.outer(np.outer(out.s, out.xi).reshape(-1), chi_bar(*args(0)[:3]))
    np.testing.assert_allclose(c.theta, expected, rtol=1e-12)
    c = make(gamma=1e6, theta_bar=10.0, eps=1.0)
    rng = np.random.default_rng(0)
    for k in range(2000):
        a = list(args(k))
        a[3] = a[3] + rng.normal(scale=2.0, size=2)
        c.control(*a)
        c.adapt(1e-3)
        assert float(np.sum(c.theta ** 2)) <= 10.0 + 1e-9


def test_state_round_trip_and_errors() -> None:
    c = make(2)
    for k in range(10):
        c.control(*args(k))
        c.adapt(1e-3)
    st = c.get_state()
    first = [c.control(*args(k)).u.copy() for k in range(10, 13) if c.adapt(1e-3) is None]
    c.set_state(st)
    second = [c.control(*args(k)).u.copy() for k in range(10, 13) if c.adapt(1e-3) is None]
    np.testing.assert_array_equal(np.array(first), np.array(second))
    bad = list(args(0))
    bad[3] = np.array([np.nan, 0.0])
    with pytest.raises(ControllerError, match="x"):
        c.control(*bad)
    with pytest.raises(ParameterError, match="theorem"):
        make(4)
    with pytest.raises(ControllerError):
        make().adapt(1e-3)
