"""Smooth projection (seed 000 update law (10)) and eigenvalue projection."""

import numpy as np
import pytest

from fuzzycosim.controllers import (
    ParameterError,
    clip_to_ball,
    project_min_eigenvalue,
    projected_euler_step,
    smooth_projection,
)


def test_projected_euler_keeps_bound_under_adversarial_rates() -> None:
    rng = np.random.default_rng(20060101)
    theta_bar, eps, h = 4.0, 0.5, 1e-3
    theta = np.zeros((6, 3))
    for k in range(10_000):
        if k % 2 == 0:
            # Huge rate pointing outward (along theta, or random while theta == 0).
            direction = theta if np.any(theta) else rng.standard_normal(theta.shape)
            rate = rng.uniform(1e3, 1e9) * direction / np.linalg.norm(direction)
            rate = rate + 1e-3 * np.abs(rate).max() * rng.standard_normal(theta.shape)
        else:
            rate = rng.standard_normal(theta.shape) * 10.0 ** rng.uniform(-2, 8)
        theta = projected_euler_step(theta, rate, h, theta_bar, eps)
        assert float(np.sum(theta**2)) <= theta_bar


def test_continuous_time_projection_points_inward_on_boundary() -> None:
    """On and outside the outer sphere the projected rate never increases the norm."""
    rng = np.random.default_rng(7)
    theta_bar, eps = 10.0, 1.0
    for _ in range(1000):
        theta = rng.standard_normal(5)
        theta *= np.sqrt(theta_bar * rng.uniform(1.0, 1.5)) / np.linalg.norm(theta)
        rate = rng.standard_normal(5) * 100
        p = smooth_projection(theta, rate, theta_bar, eps)
        assert float(theta @ p) <= 1e-9 * np.abs(rate).max()


def test_smooth_projection_inactive_inside() -> None:
    theta = np.array([0.1, 0.2])
    rate = np.array([5.0, -3.0])
    np.testing.assert_array_equal(smooth_projection(theta, rate, 10.0, 1.0), rate)
    # Boundary layer but rate pointing inward: unchanged too.
    theta = np.array([3.0, 0.0])  # |theta|^2 = 9 -> c = 0
    np.testing.assert_array_equal(smooth_projection(theta, -theta, 10.0, 1.0), -theta)


def test_projection_parameter_validation() -> None:
    with pytest.raises(ParameterError):
        smooth_projection(np.zeros(2), np.zeros(2), 1.0, 1.0)
    with pytest.raises(ParameterError):
        smooth_projection(np.zeros(2), np.zeros(2), 1.0, 0.0)
    with pytest.raises(ParameterError):
        smooth_projection(np.zeros(2), np.zeros(3), 2.0, 1.0)
    with pytest.raises(ParameterError):
        projected_euler_step(np.zeros(2), np.zeros(2), -1e-3, 2.0, 1.0)


def test_clip_to_ball() -> None:
    rng = np.random.default_rng(3)
    for _ in range(1000):
        th = rng.standard_normal(7) * 10.0 ** rng.uniform(-3, 6)
        tb = 10.0 ** rng.uniform(-3, 3)
        out = clip_to_ball(th, tb)
        assert float(np.sum(out**2)) <= tb
        if float(np.sum(th**2)) <= tb:
            np.testing.assert_array_equal(out, th)
        else:
            np.testing.assert_allclose(out / np.linalg.norm(out), th / np.linalg.norm(th))


def test_project_min_eigenvalue() -> None:
    rng = np.random.default_rng(11)
    lam_min = 0.3
    for _ in range(500):
        m = int(rng.integers(1, 5))
        a = rng.standard_normal((m, m)) * 3
        out = project_min_eigenvalue(a, lam_min)
        np.testing.assert_array_equal(out, out.T)
        assert np.linalg.eigvalsh(out).min() >= lam_min - 1e-12
        # Feasible input is returned unchanged.
        b = a @ a.T + lam_min * np.eye(m)
        b = 0.5 * (b + b.T)
        np.testing.assert_array_equal(project_min_eigenvalue(b, lam_min), b)
    # Projection property: result is closest in Frobenius norm (spot check vs. perturbations).
    a = np.array([[1.0, 2.0], [2.0, -3.0]])
    p = project_min_eigenvalue(a, 0.5)
    d0 = np.linalg.norm(p - a)
    for _ in range(200):
        q = p + 1e-2 * rng.standard_normal((2, 2))
        q = 0.5 * (q + q.T)
        if np.linalg.eigvalsh(q).min() >= 0.5:
            assert np.linalg.norm(q - a) >= d0 - 1e-12
