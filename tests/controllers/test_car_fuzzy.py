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
