"""Fuzzy partitions, rule bases and basis functions (seed 000 (5)-(7), seed 001 (11))."""

import math

import numpy as np
import pytest

from fuzzycosim.controllers import (
    ControllerError,
    DiagonalRuleBase,
    GaussianPartition,
    ParameterError,
    ProductRuleBase,
    block_regressor,
    gaussian_membership,
    rule_table,
)

PI30 = math.pi / 30


def pendulum_rule_base() -> ProductRuleBase:
    """The 5 x 3 = 15-rule premise base of seed 001 Example 1 (GUESS centres/widths)."""
    xd = GaussianPartition(tuple(PI30 * c for c in (-1, -0.5, 0, 0.5, 1)), math.pi / 120, "xd")
    xd_dot = GaussianPartition(tuple(PI30 * c for c in (-1, 0, 1)), math.pi / 60, "xd_dot")
    return ProductRuleBase([xd, xd_dot])


def test_pendulum_base_has_15_rules_and_partition_of_unity() -> None:
    rb = pendulum_rule_base()
    assert rb.n_rules == 15
    assert rb.n_premises == 2
    rng = np.random.default_rng(1234)
    scales = [0.01, 0.1, 1.0, 10.0, 100.0, 1e3]
    for scale in scales:
        for _ in range(200):
            z = rng.uniform(-scale, scale, size=2)
            xi = rb.basis(z)
            assert xi.shape == (15,)
            assert np.all(np.isfinite(xi))
            assert np.all(xi >= 0)
            assert abs(xi.sum() - 1.0) < 1e-12
    for z in ([1e3, -1e3], [-1e3, 1e3], [1e300, -1e300], [0.0, 1e3]):
        xi = rb.basis(np.array(z))
        assert np.all(np.isfinite(xi)) and abs(xi.sum() - 1.0) < 1e-12


def test_basis_matches_direct_formula_inside_universe() -> None:
    rb = pendulum_rule_base()
    z = np.array([0.03, -0.05])
    mu_x = gaussian_membership(z[0], rb.partitions[0].centers, math.pi / 120)
    mu_v = gaussian_membership(z[1], rb.partitions[1].centers, math.pi / 60)
    mu = np.outer(mu_x, mu_v).ravel()  # first partition slowest
    np.testing.assert_allclose(rb.basis(z), mu / mu.sum(), rtol=1e-12)


def test_far_outside_selects_nearest_corner_rule() -> None:
    rb = pendulum_rule_base()
    xi = rb.basis(np.array([1e3, -1e3]))
    table = rule_table(rb)
    assert table[int(np.argmax(xi))] == (4, 0)
    assert xi.max() == pytest.approx(1.0)


def test_rule_ordering_first_partition_slowest() -> None:
    rb = pendulum_rule_base()
    table = rule_table(rb)
    assert table[:4] == [(0, 0), (0, 1), (0, 2), (1, 0)]
    assert table[-1] == (4, 2)


def test_diagonal_base_three_rules() -> None:
    parts = [GaussianPartition((-1.0, 0.0, 1.0), 0.5, f"qd{i}") for i in (1, 2)]
    rb = DiagonalRuleBase(parts)
    assert rb.n_rules == 3
    assert rule_table(rb) == [(0, 0), (1, 1), (2, 2)]
    xi = rb.basis(np.array([5e2, -5e2]))
    assert np.all(np.isfinite(xi)) and abs(xi.sum() - 1) < 1e-12


def test_product_base_four_premises_81_rules() -> None:
    parts = [GaussianPartition((-1.0, 0.0, 1.0), 0.5) for _ in range(4)]
    rb = ProductRuleBase(parts)
    assert rb.n_rules == 81
    xi = rb.basis(np.array([0.1, -3.0, 7.0, 1e3]))
    assert xi.shape == (81,) and abs(xi.sum() - 1) < 1e-12


def test_diagonal_requires_equal_sizes() -> None:
    with pytest.raises(ParameterError):
        DiagonalRuleBase([GaussianPartition((0.0, 1.0), 1.0), GaussianPartition((0.0,), 1.0)])


@pytest.mark.parametrize(
    ("centers", "sigma"),
    [((0.0, 1.0), 0.0), ((0.0, 1.0), -1.0), ((0.0, float("nan")), 1.0), ((0.0, 1.0), (1.0,)),
     ((), 1.0), ((0.0, 1.0), float("inf"))],
)
def test_partition_validation(centers: tuple[float, ...], sigma: float) -> None:
    with pytest.raises(ParameterError):
        GaussianPartition(centers, sigma)


def test_partition_per_set_sigma_and_lists() -> None:
    p = GaussianPartition([0.0, 1.0], [0.5, 2.0], "z")
    assert p.centers == (0.0, 1.0) and p.sigma == (0.5, 2.0) and p.size == 2
    np.testing.assert_allclose(p.log_membership(1.0), [-2.0, 0.0])


def test_non_finite_premise_raises() -> None:
    rb = pendulum_rule_base()
    with pytest.raises(ControllerError, match=r"premise z\[1\] is not finite"):
        rb.basis(np.array([0.0, np.nan]))
    with pytest.raises(ControllerError):
        rb.basis(np.array([0.0, 1.0, 2.0]))


def test_block_regressor() -> None:
    xi = np.array([0.2, 0.3, 0.5])
    Yd = block_regressor(xi, 2)
    assert Yd.shape == (2, 6)
    np.testing.assert_array_equal(Yd[0], [0.2, 0.3, 0.5, 0, 0, 0])
    np.testing.assert_array_equal(Yd[1], [0, 0, 0, 0.2, 0.3, 0.5])
    theta = np.arange(6.0)
    np.testing.assert_allclose(Yd @ theta, theta.reshape(2, 3) @ xi)
