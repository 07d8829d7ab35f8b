"""TwoLinkArm: dynamics invariants, and the FMU's energy conservation through fmpy."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fmus.common.integrate import rk4_integrate
from fmus.two_link_arm.dynamics import ArmParams, coriolis, energy, mass_matrix, rhs
from orchestrator.fmu import FmuInstance, load_image


def test_mass_matrix_spd_and_skew_property() -> None:
    """M(q) is symmetric positive definite over the workspace; M' - 2C is skew-symmetric."""
    a = ArmParams()
    rng = np.random.default_rng(3)
    for q in rng.uniform(-np.pi, np.pi, size=(500, 2)):
        M = mass_matrix(q, a)
        assert np.array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 0.1  # det = p1 p2 - p3^2 cos^2 q2 > 1.45
        qd = rng.normal(size=2)
        h = 1e-7
        Mdot = (mass_matrix(q + h * qd, a) - mass_matrix(q - h * qd, a)) / (2 * h)
        N = Mdot - 2 * coriolis(q, qd, a)
        np.testing.assert_allclose(N + N.T, 0.0, atol=1e-6)


def test_energy_conserved_without_friction_gravity_torque() -> None:
    """Free motion (friction and gravity off, no torque): energy drift at RK4's order."""
    a = ArmParams(g=0.0, Fv=np.zeros(2), Fc=np.zeros(2), Fs=np.zeros(2))
    x = np.array([0.3, -0.8, 1.5, -2.0])
    e0 = energy(x, a)
    u = np.zeros(4)
    drift = {}
    for h in (1e-3, 5e-4):
        xx = x.copy()
        for k in range(round(2.0 / h)):
            xx = rk4_integrate(lambda t, y, v: rhs(t, y, v, a), k * h, xx, u, h, 1)
        drift[h] = abs(energy(xx, a) - e0)
    assert drift[1e-3] < 1e-8 * max(1.0, e0)
    assert drift[5e-4] < drift[1e-3] / 8  # fourth order: about 1/16


def test_energy_with_gravity_is_conserved_too() -> None:
    """With gravity on, the potential P = g (p4 sin q1 + p5 sin q12) completes the energy."""
    a = ArmParams(Fv=np.zeros(2), Fc=np.zeros(2), Fs=np.zeros(2))
    x = np.array([0.5, 0.5, 0.0, 0.0])
    e0 = energy(x, a)
    for k in range(2000):
        x = rk4_integrate(lambda t, y, v: rhs(t, y, v, a), k * 1e-3, x, np.zeros(4), 1e-3, 4)
    assert abs(energy(x, a) - e0) < 1e-8 * abs(e0) + 1e-9


def test_fmu_energy_output_conserved(fmu_paths: dict[str, Path]) -> None:
    """Through FMI: with friction and gravity set to 0 and no torque, the FMU's energy
    output stays at its initial value to the integrator's accuracy over 2 s."""
    inst = FmuInstance("arm_energy", load_image(fmu_paths["TwoLinkArm"]))
    inst.instantiate()
    inst.setup_experiment(0.0, None)
    inst.enter_initialization_mode()
    for name, v in {"g": 0.0, "Fv[1]": 0.0, "Fv[2]": 0.0, "Fc[1]": 0.0, "Fc[2]": 0.0,
                    "Fs[1]": 0.0, "Fs[2]": 0.0, "q_dot0[1]": 1.5, "q_dot0[2]": -2.0}.items():
        inst.set_start(name, v, "test")
    inst.exit_initialization_mode()
    port = inst.make_real_port(["energy"], "test")
    e0 = float(port.read()[0])
    for k in range(2000):
        inst.do_step(k * 1e-3, 1e-3)
    assert e0 > 1.0
    assert abs(float(port.read()[0]) - e0) < 1e-8 * e0
    inst.terminate()
    inst.free()


def test_noise_is_seeded(fmu_paths: dict[str, Path]) -> None:
    """Equal seeds give bit-equal noisy measurements; another seed differs; truth is noise-free."""
    def run(seed: int) -> np.ndarray:
        inst = FmuInstance(f"arm_noise_{seed}_{np.random.default_rng().integers(1e9)}",
                           load_image(fmu_paths["TwoLinkArm"]))
        inst.instantiate()
        inst.setup_experiment(0.0, None)
        inst.enter_initialization_mode()
        for name, v in {"noise_std": 1e-3, "seed": seed}.items():
            inst.set_start(name, v, "test")
        inst.exit_initialization_mode()
        port = inst.make_real_port(["q[1]", "q_true[1]"], "test")
        rows = []
        for k in range(50):
            inst.do_step(k * 1e-3, 1e-3)
            rows.append(port.read().copy())
        inst.terminate()
        inst.free()
        return np.array(rows)

    a, b, c = run(5), run(5), run(6)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a[:, 0], c[:, 0])
    np.testing.assert_array_equal(a[:, 1], c[:, 1])
    assert 2e-4 < np.std(a[:, 0] - a[:, 1]) < 5e-3


@pytest.mark.parametrize("name,value,word", [("p1", -1.0, "p1"), ("p3", 5.0, "positive definite")])
def test_bad_arm_parameters(fmu_paths: dict[str, Path], name: str, value: float, word: str) -> None:
    from orchestrator.errors import FMUError

    inst = FmuInstance(f"arm_bad_{name}", load_image(fmu_paths["TwoLinkArm"]))
    inst.instantiate()
    inst.setup_experiment(0.0, None)
    inst.enter_initialization_mode()
    inst.set_start(name, value, "test")
    with pytest.raises(FMUError) as info:
        inst.exit_initialization_mode()
    assert word in str(info.value)
    inst.free()
