"""The compiled kernels against their own Python source (``.py_func``): equal to 1e-12.

Each kernel is one function: numba compiles it, and without numba the same function runs
as Python. Here every kernel of the controllers and plants is called both ways on random
arguments (the outer function interpreted, the kernels it calls compiled); the whole FMU
stack without numba is compared in ``tests/fmus/test_kernel_fallback.py``.
"""

from __future__ import annotations

import numpy as np
import pytest

from fuzzycosim.controllers import jit
from fuzzycosim.controllers.adaptive_fuzzy import (
    adaptive_fuzzy_adapt,
    adaptive_fuzzy_control,
    adaptive_fuzzy_step,
    pack_parameters,
)
from fuzzycosim.controllers.fuzzy import DiagonalRuleBase, GaussianPartition, ProductRuleBase, fuzzy_basis
from fuzzycosim.controllers.linalg import max_abs, normal_solve, pairwise_sum, solve, sym_min_eig
from fuzzycosim.controllers.projection import (
    clip_to_ball_flat,
    project_min_eigenvalue_sym,
    projected_euler_flat,
    smooth_projection_flat,
)
from fuzzycosim.fmus.inverted_pendulum.dynamics import pendulum_f_and_g, pendulum_integrate
from fuzzycosim.fmus.reference_generator.signals import sinusoid_into
from fuzzycosim.fmus.two_link_arm.dynamics import ArmParams, arm_integrate, arm_outputs

TOL = 1e-12

pytestmark = pytest.mark.skipif(not jit.ENABLED, reason=f"kernels not compiled: {jit.REASON}")


def _close(a: object, b: object) -> None:
    if isinstance(a, tuple):
        assert isinstance(b, tuple) and len(a) == len(b)
        for x, y in zip(a, b, strict=True):
            _close(x, y)
        return
    np.testing.assert_allclose(np.asarray(a, dtype=float), np.asarray(b, dtype=float), rtol=TOL, atol=TOL)


def _both(k: object, *args: object) -> None:
    """Call the kernel compiled and interpreted on copies of ``args``; compare results and outputs."""
    a1 = [x.copy() if isinstance(x, np.ndarray) else x for x in args]
    a2 = [x.copy() if isinstance(x, np.ndarray) else x for x in args]
    r1 = k(*a1)  # type: ignore[operator]
    r2 = k.py_func(*a2)  # type: ignore[attr-defined]
    if r1 is not None:
        _close(r1, r2)
    for x, y in zip(a1, a2, strict=True):
        if isinstance(x, np.ndarray):
            _close(x, y)


def test_every_kernel_is_compiled_with_its_python_source_kept() -> None:
    ks = jit.kernels()
    assert len(ks) >= 20
    for k in ks:
        assert callable(k.py_func), k


@pytest.mark.parametrize("n", [1, 5, 8, 15, 81, 129, 324, 1000])
def test_pairwise_sum_equals_numpy_sum(n: int) -> None:
    a = np.random.default_rng(n).standard_normal(n) * 1e3
    assert pairwise_sum(a) == np.sum(a) == pairwise_sum.py_func(a)


def test_small_linear_algebra() -> None:
    rng = np.random.default_rng(1)
    for m in (1, 2, 3):
        for _ in range(20):
            B = rng.standard_normal((m, m))
            A = B @ B.T + m * np.eye(m)
            b = rng.standard_normal(m)
            _both(solve, A, b)
            np.testing.assert_allclose(solve(A, b), np.linalg.solve(A, b), rtol=1e-10, atol=1e-12)
            _both(sym_min_eig, A)
            _both(max_abs, B)
            assert max_abs(B) == np.max(np.abs(B))
            assert abs(sym_min_eig(A) - np.linalg.eigvalsh(A)[0]) < 1e-12 * max(1.0, abs(A).max())
            T = rng.standard_normal((2 * m, m))  # tall, full column rank
            _both(normal_solve, T, b)
            np.testing.assert_allclose(normal_solve(T, b), np.linalg.solve(T.T @ T, b), rtol=1e-10, atol=1e-12)


def test_max_abs_propagates_nan() -> None:
    a = np.array([[1.0, -np.inf], [np.nan, 2.0]])
    assert np.isnan(max_abs(a)) and np.isnan(max_abs.py_func(a))
    assert max_abs(a[:1]) == np.inf


def test_fuzzy_basis_kernel() -> None:
    rng = np.random.default_rng(2)
    rbs = [ProductRuleBase([GaussianPartition((-1.0, -0.5, 0.0, 0.5, 1.0), 0.3),
                            GaussianPartition((-1.0, 0.0, 1.0), 0.6)]),
           DiagonalRuleBase([GaussianPartition((-1.0, 0.0, 1.0), 0.5)] * 2)]
    for rb in rbs:
        c, s, st, idx = rb.kernel_arrays
        for scale in (0.3, 3.0, 1e3, 1e200):
            z = rng.standard_normal(rb.n_premises) * scale
            _both(fuzzy_basis, z, c, s, st, idx, np.empty(rb.n_rules))
        assert fuzzy_basis(np.array([0.0, np.nan]), c, s, st, idx, np.empty(rb.n_rules)) == 1


def test_projection_kernels() -> None:
    rng = np.random.default_rng(3)
    for n in (1, 15, 200):
        th = rng.standard_normal(n) * 3
        rt = rng.standard_normal(n) * 100
        for tb, eps in ((1e4, 1e3), (float(th @ th) * 0.9, 1.0), (float(th @ th) * 1.05, float(th @ th) * 0.5)):
            _both(smooth_projection_flat, th, rt, tb, eps)
            _both(clip_to_ball_flat, th, tb)
            _both(projected_euler_flat, th, rt, 1e-2, tb, eps)
    S = np.array([[2.0, 1.5], [1.5, 0.5]])
    _both(project_min_eigenvalue_sym, S, 0.7)


@pytest.mark.parametrize("m,r,mode,premises", [(1, 15, "ffb", "default"), (1, 15, "fb", "default"),
                                               (2, 3, "ffb", "position"), (2, 81, "fb", "default")])
def test_adaptive_fuzzy_kernels(m: int, r: int, mode: str, premises: str) -> None:
    from fuzzycosim.controllers.adaptive_fuzzy import AdaptiveFuzzyConfig

    rng = np.random.default_rng(4 + m + r)
    h_prem = m if premises == "position" else 2 * m
    if r == 81:
        rb = ProductRuleBase([GaussianPartition((-1.0, 0.0, 1.0), 0.5)] * h_prem)
    elif r == 3:
        rb = DiagonalRuleBase([GaussianPartition((-1.0, 0.0, 1.0), 0.5)] * h_prem)
    else:
        rb = ProductRuleBase([GaussianPartition((-0.1, -0.05, 0.0, 0.05, 0.1), 0.03),
                              GaussianPartition((-0.1, 0.0, 0.1), 0.05)])
    cfg = AdaptiveFuzzyConfig(mode=mode, m=m, Lam=2 * np.eye(m), K=20 * np.eye(m), psi=1.0, rho2=0.5,
                              gamma_f=50.0, gamma_g=1.0, theta_bar_f=1e4, eps_f=1e3, theta_bar_g=1e3 * r,
                              eps_g=1e2, g_min=0.5, G0=1.5 * np.eye(m), premises=premises)
    P = pack_parameters(cfg, cfg.Lam, cfg.K)
    c, s, st, idx = rb.kernel_arrays
    theta_f = rng.standard_normal(m * r)
    A = rng.standard_normal((r, m, m)) * 0.3
    Theta_g = np.ascontiguousarray(A + np.transpose(A, (0, 2, 1)) + 1.5 * np.eye(m))
    w = rng.standard_normal((5, m)) * 0.1
    _both(adaptive_fuzzy_control, P, c, s, st, idx, theta_f, Theta_g, w, np.empty((6, m)), np.empty(r),
          np.empty(3))
    sig, xi = rng.standard_normal(m), rng.random(r)
    xi /= xi.sum()
    u_ff = rng.standard_normal(m) * 10
    _both(adaptive_fuzzy_adapt, P, theta_f, Theta_g, sig, xi, u_ff, 1e-3, np.empty(m * r), np.empty((r, m, m)))
    last = np.concatenate([sig, u_ff, xi])
    _both(adaptive_fuzzy_step, P, c, s, st, idx, theta_f, Theta_g, last, 1e-3, np.empty(m * r),
          np.empty((r, m, m)), np.empty(2 * m + r), w, np.empty((6, m)), np.empty(3))


def test_plant_and_signal_kernels() -> None:
    rng = np.random.default_rng(5)
    for _ in range(10):
        x = rng.standard_normal(2) * 0.3
        _both(pendulum_f_and_g, float(x[0]), float(x[1]), 1.0, 0.1, 0.5, 9.8)
        _both(pendulum_integrate, x, float(rng.standard_normal()), 0.1, 1e-3, 4, 1.0, 0.1, 0.5, 9.8, np.empty(2))
    A = ArmParams().packed()
    for k in range(10):
        x = rng.standard_normal(4) * 0.5
        if k % 3 == 0:
            x[2] = 0.0  # a joint at rest: the stick/slip mode decision
        u = rng.standard_normal(4) * 3
        for events in (True, False):
            _both(arm_integrate, x, u, 1e-3, 4, A, events)
        _both(arm_outputs, x, rng.standard_normal(4) * 1e-3, A, np.empty(2), np.empty(2), np.empty(2),
              np.empty(2), np.empty(2))
    par = rng.random((4, 3))
    _both(sinusoid_into, 0.37, *par, np.empty(3), np.empty(3), np.empty(3))
    from fuzzycosim.fmus.object_reference.model import object_reference_into
    from fuzzycosim.fmus.unicycle_reference.model import unicycle_pose_into

    for k in range(10):
        t = float(rng.uniform(0.0, 20.0))
        _both(unicycle_pose_into, rng.standard_normal(3), t, float(rng.uniform(0, 2)),
              0.0 if k % 2 else float(rng.standard_normal()), np.empty(3))
        _both(object_reference_into, t, rng.standard_normal(2), float(rng.uniform(0, 1)),
              float(rng.standard_normal()), float(rng.standard_normal()), float(rng.uniform(0, 50)),
              np.empty(3), np.empty(3), np.empty(3), np.empty(6))


@pytest.mark.parametrize("theorem,phi", [(1, 0.0), (2, 0.0), (3, 0.0), (3, 0.05)])
def test_ts_ffa_kernels(theorem: int, phi: float) -> None:
    from fuzzycosim.controllers.ts_ffa import ts_ffa_adapt, ts_ffa_control, ts_ffa_step

    rng = np.random.default_rng(6 + theorem)
    m, r = 2, 3
    rb = DiagonalRuleBase([GaussianPartition((-1.0, 0.0, 1.0), 0.5)] * m)
    c, s, st, idx = rb.kernel_arrays
    P = np.concatenate([[theorem, 1.0, 0.5, 2.0, phi, 20.0, 1e4, 1e3], (5 * np.eye(m)).ravel(),
                        (20 * np.eye(m)).ravel()])
    theta = rng.standard_normal((m * r, 3 * m + 1))
    w = rng.standard_normal((5, m)) * 0.5
    _both(ts_ffa_control, P, c, s, st, idx, theta, w, np.empty((7, m)), np.empty(r), np.empty(3 * m + 1),
          np.empty(1))
    last = np.concatenate([rng.standard_normal(m), np.full(r, 1 / r), rng.standard_normal(3 * m + 1)])
    _both(ts_ffa_adapt, P, theta, last[:m], last[m:m + r], last[m + r:], 1e-3)
    _both(ts_ffa_step, P, c, s, st, idx, theta, last, 1e-3, np.empty_like(last), w, np.empty((7, m)),
          np.empty(1))


def test_car_kernels() -> None:
    """Seed 002: the plant, the scheduler, the torque law and the EKF, and the FMUs' step kernels."""
    from fuzzycosim.controllers.car import (
        FuzzyGainScheduler,
        adapt_kinematics,
        backstepping_adapt,
        backstepping_torque,
        bell,
        centroid,
        kinematic_controller_step,
        kinematic_speeds,
        scheduler_firing,
        scheduler_gains,
        tracking_error_into,
        wheel_commands_into,
    )
    from fuzzycosim.controllers.car_ekf import ekf_step, measurement_jacobian_into, transition_into, wrap_angle
    from fuzzycosim.fmus.car_ekf.model import ekf_slave_step
    from fuzzycosim.fmus.car_torque_controller.model import torque_slave_step
    from fuzzycosim.fmus.diff_drive_car.dynamics import CarParams, car_integrate, car_rhs, packed
    from fuzzycosim.fmus.diff_drive_car.model import car_step

    rng = np.random.default_rng(7)
    K = packed(CarParams())
    sched = FuzzyGainScheduler()
    tables = sched._tables
    for k in range(10):
        x = rng.standard_normal(5) * [3, 3, 3, 20, 20]
        tau = rng.standard_normal(2) * 30
        _both(car_rhs, x, float(tau[0]), float(tau[1]), 0.1, K, np.empty(5))
        _both(car_integrate, x, float(tau[0]), float(tau[1]), 0.1, 1e-4, 1 + k % 3, K, np.empty(5))
        _both(car_step, x, tau, 0.1, 1e-4, 2, K, 1e9 if k % 4 else 10.0, 1e4, np.empty(5), np.empty(3), np.empty(2))
        e = rng.uniform(-2.5, 2.5, 3) * [1, 1, 2.5]
        _both(bell, float(e[0]), 0.5, 2.0, 1.0)
        _both(scheduler_firing, *e, sched.a_e, sched.a_phi, sched.b, *tables[:5], np.empty(45))
        _both(scheduler_gains, *e, sched.a_e, sched.a_phi, sched.b, *tables, np.empty(3))
        _both(centroid, tables[-1], rng.random(201))
        eta, eta_c, dot = rng.standard_normal(2) * 10, rng.standard_normal(2) * 10, rng.standard_normal(2) * 50
        p, theta, last = rng.standard_normal(3) * 0.1, rng.standard_normal(2) * 0.1, np.empty(8)
        _both(backstepping_torque, eta, eta_c, dot, e, float(rng.uniform(0, 10)), p, theta, 5.0, last, np.empty(2))
        _both(backstepping_adapt, rng.standard_normal(8), 2.0, 0.3, 1e-4, p, theta)
        W = rng.standard_normal((1, 10))
        _both(torque_slave_step, W, p, theta, rng.standard_normal(8), bool(k % 2), rng.standard_normal(2),
              rng.standard_normal(2), np.array([5.0, 2.0, 0.3, 0.01]), 1e-4, bool(k % 3 == 0), True, np.empty(2),
              np.empty(3))
        xi, z = rng.standard_normal(3), rng.standard_normal(3)
        P = np.diag(rng.uniform(0.1, 1.0, 3))
        Q, R = 0.1 * np.eye(3), 3e-5 * np.eye(3)
        u, w = float(rng.standard_normal()), float(rng.standard_normal()) * (0.0 if k == 0 else 1.0)
        _both(transition_into, u, w, 1e-4, np.empty((3, 3)), np.empty(3))
        _both(measurement_jacobian_into, xi, np.empty((3, 3)))
        _both(wrap_angle, float(rng.standard_normal() * 10))
        _both(ekf_step, xi, P, Q, R, u, w, 1e-4, z)
        _both(ekf_slave_step, xi, P, Q, R, u, w, 1e-4, z, np.empty(3), np.empty(3), np.empty((3, 3)), np.empty(3))
        q, qr = rng.standard_normal(3) * [3, 3, 3], rng.standard_normal(3) * [3, 3, 3]
        _both(tracking_error_into, qr, q, np.empty(3))
        _both(kinematic_speeds, e, 1.0, 0.1, *rng.uniform(0, 10, 3))
        _both(wheel_commands_into, 5.3, 4.0, float(rng.standard_normal()), float(rng.standard_normal()), np.empty(2))
        _both(adapt_kinematics, 5.3, 4.0, 0.005, 20.75, e, 1.0, 0.2, 1e-10 if k == 3 else 2.0, 1e-3)
        for mode in (0, 1, 2):
            _both(kinematic_controller_step, q, qr, 1.0, 0.05, mode, 5.0, *sched.kernel_arguments(),
                  np.array([5.3, 4.0]), 0.005, 20.75, rng.standard_normal(6), 1e-3 if k % 2 else 0.0,
                  np.empty(3), np.empty(3), np.empty(2), np.empty(2))


def test_cooperative_robots_kernels() -> None:
    """Seed 000 §4: inverse kinematics, the reduced model's matrices and accelerations, the RK4 step."""
    from fuzzycosim.fmus.cooperative_robots.dynamics import (
        CoopParams,
        accelerations_into,
        configuration_into,
        coop_integrate,
        coop_outputs,
        coop_rhs,
        energy_of,
        ik_into,
        packed,
        residual_of,
        sigma_min_into,
    )

    rng = np.random.default_rng(8)
    P = packed(CoopParams())
    for k in range(10):
        q1 = np.array([1.0, 1.0, 0.25]) + rng.uniform(-0.2, 0.2, 3)
        if k == 0:
            q1[0] = -1.5  # out of reach of arm 1
        q1d = rng.normal(scale=0.5, size=3)
        _both(ik_into, q1, P, np.zeros(6))
        out = [np.zeros(6), np.zeros(6), np.zeros((9, 3)), np.zeros(9), np.zeros((9, 9)), np.zeros((9, 9)),
               np.zeros(9), np.zeros((6, 3)), np.zeros((6, 6))]
        _both(configuration_into, q1, q1d, P, *out)
        if k:
            configuration_into(q1, q1d, P, *out)
            th, _, J, jdq, M, C, gv = out[:7]
            _both(sigma_min_into, th, np.empty(2))
            _both(accelerations_into, J, M, jdq, C, gv, q1d, rng.normal(size=6) * 10, rng.normal(size=9),
                  np.empty(3))
        x = np.concatenate([q1, q1d])
        u = np.concatenate([rng.normal(size=6) * 10, rng.normal(size=9)])
        _both(coop_rhs, x, u, P, np.zeros(6))
        _both(coop_integrate, x, u, 1e-3, 4, P, 0.05, np.zeros(6))
        _both(coop_outputs, x, u, P, np.zeros(3), np.zeros(3), np.zeros(6), np.zeros(6), np.zeros(6), np.zeros(6),
              np.zeros(2))
        _both(energy_of, x, P)
        _both(residual_of, q1, out[0] + rng.normal(size=6) * 1e-3, P)


def test_motion_force_kernels() -> None:
    """Seed 000 Theorem 4: premise basis, chi, constraint Jacobians, control (32)/(38), update (33)/(28)."""
    from fuzzycosim.controllers.motion_force import (
        chi_into,
        constraint_jacobians_into,
        motion_force_adapt,
        motion_force_control,
        premise_basis_into,
        torque_distribution_into,
    )

    rng = np.random.default_rng(9)
    for _ in range(10):
        q1 = np.array([1.2, 0.95, 0.2]) + rng.uniform(-0.1, 0.1, 3)
        th = np.array([1.86, -1.97, 0.31, 0.87, 1.98, 0.49]) + rng.uniform(-0.1, 0.1, 6)
        q1d, v, acc = q1 + rng.normal(size=3) * 0.05, rng.normal(size=3), rng.normal(size=3)
        _both(premise_basis_into, q1d, np.array([1.0, 1.0, -0.25]), 2.0, np.empty(8))
        _both(chi_into, q1d, v, acc, np.empty(10))
        a1, a2, J = np.empty((6, 3)), np.empty((6, 6)), np.empty((9, 3))
        _both(constraint_jacobians_into, q1, th, 0.5, a1, a2, J)
        constraint_jacobians_into(q1, th, 0.5, a1, a2, J)
        _both(torque_distribution_into, rng.normal(size=9), a1, a2, np.empty(6))
        prm = np.concatenate([(5 * np.eye(3)).ravel(), (50 * np.eye(3)).ravel(), (10 * np.eye(3)).ravel(),
                              np.eye(3).ravel(), [1.0, 1.0, 1.0, 1.0, -0.25]])
        theta, e_lam = rng.normal(size=(72, 10)), rng.normal(size=6)
        _both(motion_force_control, q1, rng.normal(size=3), J, a1, a2, rng.normal(size=6) * 40, q1d, v, acc, 40.0,
              prm, theta, e_lam, np.empty(6), np.empty(9), np.empty(3), np.empty(3), np.empty(6), np.empty(6),
              np.empty(72), np.empty(10))
        for bar in (1e4, 10.0):
            _both(motion_force_adapt, theta, e_lam, rng.normal(size=72), rng.normal(size=10), rng.normal(size=6),
                  1e-3, np.array([100.0, bar, bar / 10, 10.0, 10.0]))
