"""The car's written-out fast paths against their library / reference forms."""

from __future__ import annotations

import numpy as np
import pytest

from fuzzycosim.controllers.car import BacksteppingTorque
from fuzzycosim.controllers.car_ekf import CarEKF, ChainedEKF, _inv3
from fuzzycosim.fmus.common.integrate import rk4_integrate
from fuzzycosim.fmus.diff_drive_car.dynamics import CarIntegrator, CarParams, coriolis, mass_matrix


def _matrix_rhs(t: float, x: np.ndarray, u: np.ndarray, a: CarParams) -> np.ndarray:
    """(8)-(9) as printed: ``eta' = Mbar^-1 (tau - Vbar eta)``."""
    eta = x[3:]
    v = a.c * a.b * (eta[0] + eta[1])
    w = a.c * (eta[0] - eta[1])
    eta_dot = np.linalg.solve(mass_matrix(a), u[:2] - coriolis(eta, a) @ eta)
    return np.array([v * np.cos(x[2]), v * np.sin(x[2]) + u[2], w, eta_dot[0], eta_dot[1]])


def test_car_integrator_equals_rk4_of_the_reference_rhs():
    a = CarParams()
    fast = CarIntegrator(a)
    rng = np.random.default_rng(1)
    for _ in range(200):
        x = rng.normal(size=5) * [3, 3, 3, 20, 20]
        u = rng.normal(size=3) * [50, 50, 0.2]
        h, n = float(rng.choice([1e-4, 1e-3, 1e-2])), int(rng.integers(1, 4))
        ref = rk4_integrate(lambda t, xx, uu: _matrix_rhs(t, xx, uu, a), 0.0, x, u, h, n)
        got = fast.integrate(x, u[0], u[1], u[2], h, n)
        np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12)


def test_car_integrator_rejects_a_singular_mass_matrix():
    with pytest.raises(ValueError, match="positive definite"):
        CarIntegrator(CarParams(mc=0.0, mw=0.0, Ic=0.0, Iw=0.0, Im=0.0))


def test_inv3_against_numpy_and_singular():
    rng = np.random.default_rng(2)
    for _ in range(100):
        S = rng.normal(size=(3, 3)) + 3 * np.eye(3)
        np.testing.assert_allclose(_inv3(S), np.linalg.inv(S), rtol=1e-10, atol=1e-12)
    with pytest.raises(np.linalg.LinAlgError, match="singular"):
        _inv3(np.ones((3, 3)))


def test_chained_ekf_equals_filterpy_over_a_noisy_run():
    args = (np.array([-3.0, 2.0, 5.68]), np.diag([0.9, 0.7, 0.7]), 0.1 * np.eye(3), 3e-5 * np.eye(3))
    ref, fast = CarEKF(*args), ChainedEKF(*args)
    rng = np.random.default_rng(3)
    q = np.array([-3.0, 2.0, 5.68])
    for k in range(5000):
        u, w = 1.0 + 0.3 * np.sin(k * 1e-3), 0.5 * np.cos(k * 2e-3)
        q = q + 1e-4 * np.array([u * np.cos(q[2]), u * np.sin(q[2]), w])
        z = q + rng.normal(scale=np.sqrt(3e-5), size=3)
        a, b = ref.step(u, w, 1e-4, z), fast.step(u, w, 1e-4, z)
        np.testing.assert_allclose(b, a, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(fast.P, ref.P, rtol=1e-8, atol=1e-14)
    np.testing.assert_allclose(fast.x, ref.x, rtol=1e-9, atol=1e-9)
    state = fast.get_state()
    other = ChainedEKF(*args)
    other.set_state(state)
    np.testing.assert_array_equal(other.pose(), fast.pose())


def _reference_torque(law, eta, eta_c, eta_c_dot, e, ky):
    """(56) in matrix form, as written in seed-models §3.5."""
    Y = BacksteppingTorque.regressor(eta, eta_c, eta_c_dot)
    ky = max(ky, 1e-9)
    g1 = np.array([-e[0], -np.sin(e[2]) / ky])
    g2 = np.array([-e[0], np.sin(e[2]) / ky])
    eta_t = eta - eta_c
    tau = -law.Kd * eta_t + Y @ law.p - np.array([g1 @ law.theta, g2 @ law.theta])
    p_next = law.p - 1e-4 * law.C * (Y.T @ eta_t)
    th_next = law.theta + 1e-4 * law.L * (g1 * eta_t[0] + g2 * eta_t[1])
    return tau, p_next, th_next


def test_torque_law_equals_its_matrix_form():
    rng = np.random.default_rng(4)
    law = BacksteppingTorque(np.array([0.1, 0.02, 0.003]), np.array([0.06, 0.08]), Kd=5.0, C=2.0, L=0.3)
    for _ in range(200):
        eta, eta_c, dot = rng.normal(size=2) * 10, rng.normal(size=2) * 10, rng.normal(size=2) * 50
        e, ky = rng.normal(size=3), float(rng.uniform(0, 10))
        tau_ref, p_ref, th_ref = _reference_torque(law, eta, eta_c, dot, e, ky)
        np.testing.assert_allclose(law.torque(eta, eta_c, dot, e, ky), tau_ref, rtol=1e-12, atol=1e-12)
        law.adapt(1e-4)
        np.testing.assert_allclose(law.p, p_ref, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(law.theta, th_ref, rtol=1e-12, atol=1e-15)
