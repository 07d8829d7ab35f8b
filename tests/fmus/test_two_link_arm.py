"""TwoLinkArm: dynamics invariants, and the FMU's energy conservation through fmpy."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fuzzycosim.fmus.common.integrate import rk4_integrate
from fuzzycosim.fmus.two_link_arm.dynamics import ArmParams, coriolis, energy, mass_matrix, rhs
from fuzzycosim.orchestrator.fmu import FmuInstance, load_image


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
    from fuzzycosim.orchestrator.errors import FMUError

    inst = FmuInstance(f"arm_bad_{name}", load_image(fmu_paths["TwoLinkArm"]))
    inst.instantiate()
    inst.setup_experiment(0.0, None)
    inst.enter_initialization_mode()
    inst.set_start(name, value, "test")
    with pytest.raises(FMUError) as info:
        inst.exit_initialization_mode()
    assert word in str(info.value)
    inst.free()


def _hybrid_reference(x0: np.ndarray, taus: np.ndarray, h: float, a: ArmParams) -> np.ndarray:
    """Tight open-loop reference with the friction switches as events: ``solve_ivp``
    (DOP853, rtol = atol = 1e-12) mode by mode, the torque held over each step of ``h``.

    In a mode the friction sign of each moving joint is frozen (smooth dynamics) and a
    joint at rest is held (``q_i'' = 0``, its friction whatever keeps it there); the mode
    ends when a moving joint's speed reaches zero or a held joint's friction would exceed
    its static level Fs. At zero speed the first consistent choice of {held, +, -} is
    taken (held: friction within Fs; moving with sign s: s q'' >= 0). Written here on its
    own, from the model's M, C, g, to check the FMU's integrator."""
    import itertools

    from scipy.integrate import solve_ivp

    from fuzzycosim.fmus.two_link_arm.dynamics import gravity

    def parts(x: np.ndarray, u: np.ndarray, s: np.ndarray, held: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        q, qd = x[:2], x[2:]
        M = mass_matrix(q, a)
        b = u - coriolis(q, qd, a) @ qd - gravity(q, a)
        F = a.Fv * qd + (a.Fc + (a.Fs - a.Fc) * np.exp(-((qd / a.vs) ** 2))) * s
        if held.all():
            return np.zeros(2), b
        if held.any():
            i = int(np.argmax(held))
            j = 1 - i
            qdd, Fr = np.zeros(2), np.zeros(2)
            qdd[j] = (b[j] - F[j]) / M[j, j]
            Fr[i] = b[i] - M[i, j] * qdd[j]
            return qdd, Fr
        return np.linalg.solve(M, b - F), np.zeros(2)

    def mode(x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        s0 = np.sign(x[2:])
        zero = [i for i in range(2) if x[2 + i] == 0.0]
        for combo in itertools.product((0.0, 1.0, -1.0), repeat=len(zero)):
            s, held = s0.copy(), np.zeros(2, dtype=bool)
            for i, c in zip(zero, combo, strict=True):
                held[i], s[i] = c == 0.0, c
            qdd, Fr = parts(x, u, s, held)
            if all(abs(Fr[i]) <= (1 - 1e-9) * a.Fs[i] if c == 0.0 else c * qdd[i] >= -1e-9
                   for i, c in zip(zero, combo, strict=True)):
                return s, held
        raise AssertionError(f"no consistent friction mode at {x}")

    out, x = [], np.array(x0, dtype=float)
    for n, u in enumerate(taus):
        t, t_end = n * h, (n + 1) * h
        while t < t_end - 1e-15:
            s, held = mode(x, u)

            def f(_t: float, y: np.ndarray, s: np.ndarray = s, held: np.ndarray = held,
                  u: np.ndarray = u) -> np.ndarray:
                return np.concatenate([np.where(held, 0.0, y[2:]), parts(y, u, s, held)[0]])

            events = []
            for i in range(2):
                def ev(_t: float, y: np.ndarray, i: int = i, s: np.ndarray = s, held: np.ndarray = held,
                       u: np.ndarray = u) -> float:
                    return a.Fs[i] - abs(parts(y, u, s, held)[1][i]) if held[i] else s[i] * y[2 + i]
                ev.terminal, ev.direction = True, -1
                events.append(ev)
            sol = solve_ivp(f, (t, t_end), x, method="DOP853", rtol=1e-12, atol=1e-12, events=events)
            t, x = float(sol.t[-1]), sol.y[:, -1].copy()
            if sol.status == 1:
                for i in range(2):
                    if len(sol.t_events[i]) and not held[i]:
                        x[2 + i] = 0.0
        out.append(x.copy())
    return np.array(out)


@pytest.mark.parametrize("amp", [(0.0, 0.0), (20.0, 6.0)])
def test_fmu_friction_switches_against_a_tight_reference(fmu_paths: dict[str, Path],
                                                         amp: tuple[float, float]) -> None:
    """Open loop through FMI, 5 s at 1 ms from q = (0.5, 0.5) at rest, torque
    (A1 sin 2t, A2 cos 3t) held per step (zero torque: the arm falls and swings through
    several reversals): the FMU's angles stay within 1e-6 rad of the event-located
    solve_ivp reference. Measured: 5.7e-13 rad (zero torque, 10 switches) and 4.5e-12 rad
    (with torque) at the default 4 substeps, where plain RK4 across the switches
    (``friction_events = 0``) is off by 1.8e-4 and 1.2e-4 rad (2.8e-5 and 1.7e-5 with 16
    substeps): asserted above 1e-5 rad, to show the switches are what is handled."""
    h, n = 1e-3, 5000
    taus = np.array([[amp[0] * np.sin(2 * k * h), amp[1] * np.cos(3 * k * h)] for k in range(n)])
    ref = _hybrid_reference(np.array([0.5, 0.5, 0.0, 0.0]), taus, h, ArmParams())
    errs = {}
    for events in (1, 0):
        inst = FmuInstance(f"arm_events_{events}", load_image(fmu_paths["TwoLinkArm"]))
        inst.instantiate()
        inst.setup_experiment(0.0, None)
        inst.enter_initialization_mode()
        inst.set_start("friction_events", events, "test")
        inst.exit_initialization_mode()
        tau_port = inst.make_real_port(["tau[1]", "tau[2]"], "test")
        q_port = inst.make_real_port(["q_true[1]", "q_true[2]"], "test")
        q = np.empty((n, 2))
        for k in range(n):
            tau_port.write(taus[k])
            inst.do_step(k * h, h)
            q[k] = q_port.read()
        inst.terminate()
        inst.free()
        errs[events] = float(np.abs(q - ref[:, :2]).max())
    assert errs[1] < 1e-6, errs
    assert errs[0] > 1e-5, errs
