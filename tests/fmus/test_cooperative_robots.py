"""CooperativeRobots: reduced dynamics against the full DAE, invariants, workspace limits."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from fuzzycosim.fmus.common.integrate import rk4_integrate
from fuzzycosim.fmus.cooperative_robots.dynamics import (
    CoopParams,
    KinematicsError,
    accelerations,
    constraint_force,
    constraint_residual,
    dae_accelerations,
    energy,
    internal_force,
    inverse_kinematics,
    rhs,
    state_of,
)
from fuzzycosim.orchestrator.errors import FMUError
from fuzzycosim.orchestrator.fmu import FmuInstance, load_image

P = CoopParams()


def test_inverse_kinematics_matches_the_seed_values() -> None:
    th = inverse_kinematics(np.array([1.25, 1.0, 0.25]), P)
    np.testing.assert_allclose(th, [1.80, -1.90, 0.35, 0.85, 1.91, 0.63], atol=0.01)
    assert constraint_residual(np.array([1.25, 1.0, 0.25]), th, P) < 1e-15


def test_reduced_dynamics_agree_with_index1_dae() -> None:
    """q'' and lambda of the reduced model equal the KKT solve of the 9-coordinate model."""
    rng = np.random.default_rng(4)
    for _ in range(20):
        q1 = np.array([1.0, 1.0, 0.25]) + rng.uniform(-0.2, 0.2, 3)
        q1d = rng.normal(scale=0.5, size=3)
        tau = rng.normal(scale=10.0, size=6)
        cfg = state_of(q1, q1d, P)
        a = accelerations(cfg, q1d, tau, np.zeros(9))
        lam = constraint_force(cfg, q1d, a, tau, np.zeros(9))
        qdd, lam_dae = dae_accelerations(q1, q1d, tau, P)
        np.testing.assert_allclose(cfg.J @ a + cfg.Jdot_q1d, qdd, atol=1e-7)
        np.testing.assert_allclose(lam, lam_dae, atol=1e-6 * (1 + np.abs(lam_dae).max()))
        lam_i = internal_force(lam, cfg.A1)
        np.testing.assert_allclose(cfg.A1.T @ lam_i, 0.0, atol=1e-9)  # internal: moves nothing


def test_velocity_kinematics_by_finite_differences() -> None:
    q1, q1d = np.array([1.1, 0.9, 0.3]), np.array([0.2, -0.1, 0.4])
    cfg = state_of(q1, q1d, P)
    h = 1e-7
    fd = (inverse_kinematics(q1 + h * q1d, P) - inverse_kinematics(q1 - h * q1d, P)) / (2 * h)
    np.testing.assert_allclose(cfg.thd, fd, atol=1e-7)


def test_energy_conserved_without_gravity_and_torque() -> None:
    p0 = dataclasses.replace(P, g=0.0)
    x = np.array([1.25, 1.0, 0.25, 0.2, -0.3, 0.5])
    e0 = energy(x, p0)
    for k in range(1000):
        x = rk4_integrate(lambda t, y, u: rhs(t, y, u, p0), k * 1e-3, x, np.zeros(15), 1e-3, 2)
    assert abs(energy(x, p0) - e0) < 1e-9 * e0
    assert constraint_residual(x[:3], inverse_kinematics(x[:3], P), P) < 1e-12


def test_out_of_reach_is_an_error_not_nan(fmu_paths: dict[str, Path]) -> None:
    """An object pose an arm cannot reach: KinematicsError in the model; through FMI the
    initialization fails with a message naming the arm, and a run that drives the object
    out of reach ends with fmi2Discard and a message naming the cause, never NaN outputs: an
    arm thrown towards its reach limit is stopped while still nearly stretched (singular
    configuration), before the pose leaves its reach."""
    with pytest.raises(KinematicsError, match="arm 1"):
        inverse_kinematics(np.array([-1.5, 1.0, 0.0]), P)
    inst = FmuInstance("coop_reach", load_image(fmu_paths["CooperativeRobots"]))
    inst.instantiate()
    inst.setup_experiment(0.0, None)
    inst.enter_initialization_mode()
    inst.set_start("q1_0[1]", -1.5, "test")
    with pytest.raises(FMUError) as info:
        inst.exit_initialization_mode()
    assert "cannot reach" in str(info.value)
    inst2 = FmuInstance("coop_reach2", load_image(fmu_paths["CooperativeRobots"]))
    inst2.instantiate()
    inst2.setup_experiment(0.0, None)
    inst2.enter_initialization_mode()
    inst2.set_start("q1_dot0[2]", 3.0, "test")  # thrown upwards, no torque: leaves the workspace
    inst2.exit_initialization_mode()
    out = inst2.make_real_port(["q1[1]", "q1[2]", "residual"], "test")
    with pytest.raises(FMUError) as info2:
        for k in range(5000):
            inst2.do_step(k * 1e-3, 1e-3)
            assert np.all(np.isfinite(out.read()))
    log = " ".join(inst2.log)
    assert info2.value.status == 2 and "singular configuration" in log and "stretched" in log, log
    inst2.terminate()
    inst2.free()


def test_folded_configuration_rejected_before_it_is_entered(fmu_paths: dict[str, Path]) -> None:
    """With zero torques the object falls and arm 2 folds (theta_22 -> pi). Without a check
    the reduced model passes through the singular configuration, where the fixed elbow
    branch of the inverse kinematics flips and the energy jumps from 98.9 J to about 1.6e7 J
    within three steps. The FMU rejects the substep at which an arm's constraint Jacobian
    A2 has its smallest singular value below ``min_sigma`` = 0.05 (0.50 .. 0.62 along the
    coop-robots scenario): measured, at about 0.50 s with theta_22 = 3.07 rad; the energy of
    every accepted step equals the initial 98.89 J to 1e-9 relative (no friction, no torque)
    and the message names the folded arm."""
    inst = FmuInstance("coop_fold", load_image(fmu_paths["CooperativeRobots"]))
    inst.instantiate()
    inst.setup_experiment(0.0, None)
    inst.enter_initialization_mode()
    inst.exit_initialization_mode()
    port = inst.make_real_port(["energy", "theta[5]"], "test")
    e0 = float(port.read()[0])
    energies, t_fail = [], None
    with pytest.raises(FMUError) as info:
        for k in range(3000):
            t_fail = k * 1e-3
            inst.do_step(k * 1e-3, 1e-3)
            energies.append(float(port.read()[0]))
    log = " ".join(inst.log)
    assert info.value.status == 2 and "singular configuration: arm 2 is nearly folded" in log, log
    assert 0.4 < t_fail < 0.6, t_fail
    assert np.max(np.abs(np.array(energies) - e0)) < 1e-9 * e0
    inst.terminate()
    inst.free()


def test_arm_conditioning_equals_the_singular_values() -> None:
    """The closed-form smallest singular value of each arm's block of A2 against numpy's SVD."""
    from fuzzycosim.fmus.cooperative_robots.dynamics import A2, arm_conditioning

    rng = np.random.default_rng(12)
    for _ in range(500):
        th = rng.uniform(-3.2, 3.2, 6)
        ref = [np.linalg.svd(A2(th)[3 * j:3 * j + 3, 3 * j:3 * j + 3], compute_uv=False).min() for j in range(2)]
        np.testing.assert_allclose(arm_conditioning(th), ref, rtol=0, atol=1e-9)


def test_initial_forces_do_not_depend_on_the_torques_set(fmu_paths: dict[str, Path]) -> None:
    """ModelStructure declares no dependency of the force outputs on any input, in Outputs and
    in InitialUnknowns: in initialization mode they are the forces under the inputs' start
    values, whatever torques a host sets before leaving it (OMSimulator and ecos set the
    controller's initial torques, our master does not), read before or after
    fmi2ExitInitializationMode. The first step then integrates under the torques set."""
    forces = ["lambda_I[1]", "lambda_I[2]", "lambda_c[1]", "lambda_c[6]"]
    runs = {}
    for torque in (0.0, 25.0):
        inst = FmuInstance(f"coop_init_{torque:g}", load_image(fmu_paths["CooperativeRobots"]))
        inst.instantiate()
        inst.setup_experiment(0.0, None)
        inst.enter_initialization_mode()
        tau = inst.make_real_port([f"tau[{i}]" for i in range(1, 7)], "test")
        tau.values[:] = torque
        tau.write()
        port = inst.make_real_port([*forces, "q1_dot[2]"], "test")
        during = port.read().copy()
        inst.exit_initialization_mode()
        after = port.read().copy()
        inst.do_step(0.0, 1e-3)
        runs[torque] = (during, after, port.read().copy())
        inst.terminate()
        inst.free()
    (d0, a0, s0), (d1, a1, s1) = runs[0.0], runs[25.0]
    np.testing.assert_array_equal(d0, d1)
    np.testing.assert_array_equal(a0, a1)
    np.testing.assert_array_equal(d0, a0)
    assert abs(d0[0]) > 1.0  # the squeeze under gravity alone, not a zero
    assert np.max(np.abs(s1 - s0)) > 1e-3  # the torques set act over the first step
