"""Seed 002's fuzzy gain scheduler against scikit-fuzzy, and the other kinematic laws."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fuzzycosim.controllers.car import (
    RULES,
    FuzzyGainScheduler,
    constant_gains,
    gbell,
    kinematic_commands,
    linear_gains,
    tracking_error,
)

skfuzzy = pytest.importorskip("skfuzzy")

EX = {"S": 0.0, "M": 1.0, "H": 2.0}
EF = {"S1": 0.0, "M1": math.pi / 2, "OPP": math.pi, "M2": 3 * math.pi / 2, "S2": 2 * math.pi}
OUT = {"S": 0.0, "M": 5.0, "H": 10.0}


def skfuzzy_gains(ex: float, ey: float, ephi: float) -> np.ndarray:
    """The same Mamdani inference composed from scikit-fuzzy's gbellmf, fmin/fmax and defuzz."""
    x, y, f = min(abs(ex), 2.0), min(abs(ey), 2.0), min(abs(ephi), 2 * math.pi)
    z = np.linspace(0.0, 10.0, 201)
    out = {k: skfuzzy.gbellmf(z, 2.5, 2.0, c) for k, c in OUT.items()}
    res = []
    for j in range(3):
        agg = np.zeros_like(z)
        for r in RULES:
            w = min(float(skfuzzy.gbellmf(np.array([x]), 0.5, 2.0, EX[r[0]])[0]),
                    float(skfuzzy.gbellmf(np.array([y]), 0.5, 2.0, EX[r[1]])[0]),
                    float(skfuzzy.gbellmf(np.array([f]), math.pi / 4, 2.0, EF[r[2]])[0]))
            agg = np.fmax(agg, np.fmin(w, out[r[3 + j]]))
        res.append(skfuzzy.defuzz(z, agg, "centroid"))
    return np.array(res)


def test_45_rules() -> None:
    assert len(RULES) == 45
    assert len({r[:3] for r in RULES}) == 45


def test_gbell_matches_skfuzzy() -> None:
    x = np.linspace(-3, 9, 500)
    np.testing.assert_allclose(gbell(x, 0.7, 2.0, 1.3), skfuzzy.gbellmf(x, 0.7, 2.0, 1.3), atol=1e-15)


def test_scheduler_equals_skfuzzy_on_1000_random_inputs() -> None:
    sched = FuzzyGainScheduler()
    rng = np.random.default_rng(2026)
    worst = 0.0
    for _ in range(1000):
        ex, ey = rng.uniform(-2.5, 2.5, 2)
        ephi = rng.uniform(-2 * math.pi, 2 * math.pi)
        worst = max(worst, float(np.max(np.abs(sched.gains(ex, ey, ephi) - skfuzzy_gains(ex, ey, ephi)))))
    assert worst <= 1e-6, worst


def test_gains_stay_positive_and_bounded() -> None:
    """The centroid over [0, 10] keeps k > 0 (outputs never reach the universe's ends)."""
    sched = FuzzyGainScheduler()
    rng = np.random.default_rng(1)
    for _ in range(200):
        k = sched.gains(*rng.uniform(-3, 3, 2), rng.uniform(-7, 7))
        assert np.all(k > 0) and np.all(k < 10)


def test_kinematic_law_and_baselines() -> None:
    e = tracking_error(np.array([1.0, 2.0, 0.5]), np.array([0.0, 0.0, 0.0]))
    np.testing.assert_allclose(e, [1.0, 2.0, 0.5])
    e = tracking_error(np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, math.pi / 2]))
    np.testing.assert_allclose(e, [0.0, -1.0, -math.pi / 2], atol=1e-15)
    np.testing.assert_array_equal(constant_gains(0.1, 0.2, 0.3), [5, 5, 5])
    np.testing.assert_allclose(linear_gains(0.1, -0.2, 0.3), [0.5, 1.0, 1.5])
    uc, vc = kinematic_commands(np.array([0.1, 0.2, 0.0]), 1.0, 0.0, np.array([5.0, 5.0, 5.0]))
    assert uc == pytest.approx(1.5) and vc == pytest.approx(1.0)


def _kinematic_by_hand(q, qr, ur, vr, k, a, b, gamma, delta, last, h):  # noqa: ANN001, ANN202
    """(41) then (24) and (48) written out as seed 002 prints them (independent of the kernels)."""
    if last is not None:
        e0, uc0, vc0, ky0 = last
        a = a + h * gamma * e0[0] * uc0
        if ky0 > 1e-9:
            b = b + h * delta * vc0 * math.sin(e0[2]) / ky0
    c, s = math.cos(q[2]), math.sin(q[2])
    d = [qr[i] - q[i] for i in range(3)]
    e = [c * d[0] + s * d[1], -s * d[0] + c * d[1], d[2]]
    kx, ky, kf = k(e)
    uc = ur * math.cos(e[2]) + kx * e[0]
    vc = vr + ur * (ky * e[1] + kf * math.sin(e[2]))
    return e, [kx, ky, kf], [a * uc + b * vc, a * uc - b * vc], uc, vc, a, b


@pytest.mark.parametrize("mode", [0, 1, 2])
def test_kinematic_controller_step_is_the_papers_law(mode: int) -> None:
    """Ten steps of the compiled controller step equal (41), (24) and (48) written out, for
    the fuzzy (0), constant (1) and linear (2) gains; a non-finite command changes nothing
    but the adapted estimates."""
    from fuzzycosim.controllers.car import kinematic_controller_step

    sched = FuzzyGainScheduler()
    gains_of = {0: lambda e: list(sched.gains(*e)), 1: lambda e: [5.0, 5.0, 5.0],
                2: lambda e: [5.0 * abs(v) for v in e]}[mode]
    rng = np.random.default_rng(11)
    ab, last = np.array([5.3, 4.0]), np.zeros(6)
    e, g, eta_c, uv = np.empty(3), np.empty(3), np.empty(2), np.empty(2)
    a, b, prev = 5.3, 4.0, None
    for n in range(10):
        q, qr = rng.standard_normal(3), rng.standard_normal(3)
        h = 1e-3 if n else 0.0
        assert kinematic_controller_step(q, qr, 1.0, 0.05, mode, 5.0, *sched.kernel_arguments(), ab, 0.005, 20.75,
                                         last, h, e, g, eta_c, uv)
        e_r, g_r, eta_r, uc, vc, a, b = _kinematic_by_hand(q, qr, 1.0, 0.05, gains_of, a, b, 0.005, 20.75, prev, h)
        np.testing.assert_allclose(e, e_r, rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(g, g_r, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(eta_c, eta_r, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose([*uv, *ab], [uc, vc, a, b], rtol=1e-12, atol=1e-12)
        prev = (e_r, uc, vc, g_r[1])
    before = (e.copy(), g.copy(), eta_c.copy(), uv.copy(), last.copy())
    assert not kinematic_controller_step(np.array([0.0, 0.0, np.nan]), qr, 1.0, 0.05, mode, 5.0,
                                         *sched.kernel_arguments(), ab, 0.005, 20.75, last, 1e-3, e, g, eta_c, uv)
    for x, y in zip(before, (e, g, eta_c, uv, last), strict=True):
        np.testing.assert_array_equal(x, y)
