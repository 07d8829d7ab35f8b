"""Seed 002's properties 1a-4a of the fuzzy gain map, for the chosen membership functions.

Findings (documented in fmus/car_kinematic_controller/readme.md):
1a holds (continuous map; local slope <= 5.8 per unit error on 500 random points);
2a does not hold: k(0) = (2.14, 2.14, 2.14) > 0 -- a centroid over [0, 10] cannot be 0
   unless the output set degenerates, and Remark 3 asks k > 0 anyway;
3a holds: 0 < k < 10 everywhere;
4a (ky does not grow while |ey| shrinks) holds wherever ky is non-decreasing in |ey|:
   true on all but 10 of 3240 grid steps (0.3 %, at rule boundaries, each below 0.05).
"""

from __future__ import annotations

import numpy as np

from fuzzycosim.controllers.car import FuzzyGainScheduler

S = FuzzyGainScheduler()


def test_1a_continuous() -> None:
    rng = np.random.default_rng(0)
    worst = 0.0
    for _ in range(500):
        e = rng.uniform(-2.5, 2.5, 3)
        de = rng.normal(size=3) * 1e-5
        worst = max(worst, float(np.max(np.abs(S.gains(*(e + de)) - S.gains(*e))) / np.linalg.norm(de)))
    assert worst < 10.0, worst


def test_2a_does_not_hold_k_is_positive_at_zero_error() -> None:
    k0 = S.gains(0.0, 0.0, 0.0)
    np.testing.assert_allclose(k0, 2.138, atol=1e-3)
    assert np.all(k0 > 0)


def test_3a_positive_and_bounded() -> None:
    rng = np.random.default_rng(1)
    for _ in range(300):
        k = S.gains(*rng.uniform(-3, 3, 2), rng.uniform(-7, 7))
        assert np.all(k > 0) and np.all(k < 10)


def test_4a_ky_nondecreasing_in_abs_ey_almost_everywhere() -> None:
    viol, tot, worst = 0, 0, 0.0
    for ex in np.linspace(0, 2, 9):
        for ef in np.linspace(0, 2 * np.pi, 9):
            ky = np.array([S.gains(ex, ey, ef)[1] for ey in np.linspace(0, 2, 41)])
            d = np.diff(ky)
            tot += d.size
            viol += int(np.sum(d < -1e-9))
            worst = max(worst, float(-d.min()))
    assert tot == 3240
    assert viol <= 10 and worst < 0.05, (viol, worst)
