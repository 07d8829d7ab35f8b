"""FFB adaptive fuzzy controller of seed 001 and its FB baseline (reconstructed laws).

Closed loop on the scalar plant x'' = -2 sin(x) + 1.5 u (so f = -2 sin x, G = 1.5),
xd = 0.1 sin t, RK4 with 1 ms steps for 10 s, control and adaptation at every step
(zero-order hold on u).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from fuzzycosim.controllers import (
    AdaptiveFuzzyConfig,
    AdaptiveFuzzyController,
    ControllerError,
    GaussianPartition,
    ParameterError,
    ProductRuleBase,
    block_regressor,
)

A = 0.1  # reference amplitude
H = 1e-3
LAM = 2.0
K_GAIN = 3.58  # H-infinity design for this plant: test_lmi.test_design_m1_from_sampled_psi


def rule_base() -> ProductRuleBase:
    return ProductRuleBase(
        [
            GaussianPartition(tuple(A * c for c in (-1, -0.5, 0, 0.5, 1)), A / 4, "z1"),
            GaussianPartition(tuple(A * c for c in (-1, 0, 1)), A / 2, "z2"),
        ]
    )


def config(mode: str, gamma_f: float = 10.0, gamma_g: float = 1.0) -> AdaptiveFuzzyConfig:
    ffb = mode == "ffb"
    return AdaptiveFuzzyConfig(
        mode=mode, m=1, Lam=np.array([[LAM]]), K=np.array([[K_GAIN]]),
        psi=1.0 if ffb else 0.0, rho2=0.5 if ffb else 0.0,
        gamma_f=gamma_f, gamma_g=gamma_g, theta_bar_f=50.0, eps_f=5.0,
        theta_bar_g=100.0, eps_g=10.0, g_min=0.5, G0=np.array([[1.0]]),
    )


def plant(x: np.ndarray, u: float) -> np.ndarray:
    return np.array([x[1], -2.0 * math.sin(x[0]) + 1.5 * u])


def reference(t: float) -> tuple[list[float], list[float], list[float]]:
    return [A * math.sin(t)], [A * math.cos(t)], [-A * math.sin(t)]


def simulate(ctrl: AdaptiveFuzzyController, n_steps: int, x0: np.ndarray, k0: int = 0):
    """Run the loop; return final state and per-step records."""
    x = np.array(x0, dtype=float)
    rec: dict[str, list] = {"e": [], "u": [], "gmin": [], "thf": [], "thg": [], "t": []}
    for k in range(k0, k0 + n_steps):
        t = k * H
        xd, xdd, xddd = reference(t)
        out = ctrl.control(xd, xdd, xddd, x[:1], x[1:])
        ctrl.adapt(H)
        u = float(out.u[0])
        k1 = plant(x, u)
        k2 = plant(x + H / 2 * k1, u)
        k3 = plant(x + H / 2 * k2, u)
        k4 = plant(x + H * k3, u)
        x = x + H / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        rec["e"].append(out.e[0])
        rec["u"].append(u)
        rec["gmin"].append(out.g_hat_min_eig)
        rec["thf"].append(out.theta_norm_sq_f)
        rec["thg"].append(out.theta_norm_sq_g)
        rec["t"].append(t)
    return x, {k: np.array(v) for k, v in rec.items()}


def linear_fixed_parameter_amplitude(mode: str) -> float:
    """Steady-state |e| of the loop with the initial estimates f_hat = 0, G_hat = G0 = 1.

    Linearising 2 sin x = 2 sin(xd - e) ~ 2 sin xd - 2e and dropping the (stabilising)
    damper, the error obeys e'' + 1.5 k1 e' + (1.5 K Lam + 2 - kff) e = 0.25 sin t with
    k1 = K (FFB) or K + Lam (FB, whose u_ff contains Lam e'), where the forcing
    -0.5 xd'' + 2 sin xd ~ 0.25 sin t is the part of u_f that the fixed estimates miss.
    Adaptation only has to do better than this to pass.
    """
    k1 = K_GAIN if mode == "ffb" else K_GAIN + LAM
    return 0.25 / abs(complex(-1.0 + 1.5 * K_GAIN * LAM + 2.0, 1.5 * k1))


@pytest.fixture(scope="module", params=["ffb", "fb"])
def closed_loop(request: pytest.FixtureRequest):
    mode = request.param
    ctrl = AdaptiveFuzzyController(config(mode), rule_base())
    _, rec = simulate(ctrl, 10_000, np.array([0.05, 0.0]))
    fixed = AdaptiveFuzzyController(config(mode, 0.0, 0.0), rule_base())
    _, rec0 = simulate(fixed, 10_000, np.array([0.05, 0.0]))
    return mode, rec, rec0


def test_closed_loop_tracking(closed_loop) -> None:
    mode, rec, rec0 = closed_loop
    late = rec["t"] >= 5.0
    err = float(np.max(np.abs(rec["e"][late])))
    err0 = float(np.max(np.abs(rec0["e"][late])))
    bound = linear_fixed_parameter_amplitude(mode)
    # The linear estimate describes the fixed-parameter loop to within 5 %.
    assert err0 == pytest.approx(bound, rel=0.05)
    # Adaptation must at least beat the fixed-parameter loop, by a clear margin.
    assert err < 0.8 * bound, (mode, err, bound)
    assert np.all(np.isfinite(rec["u"]))


def test_closed_loop_constraints(closed_loop) -> None:
    _, rec, _ = closed_loop
    cfg = config("ffb")
    assert np.all(rec["gmin"] >= cfg.g_min)
    assert np.all(rec["thf"] <= cfg.theta_bar_f)
    assert np.all(rec["thg"] <= cfg.theta_bar_g)


def test_projections_hold_under_aggressive_adaptation() -> None:
    """Huge gains and random signals: both balls and lambda_min(G_hat) >= g_min hold."""
    rng = np.random.default_rng(42)
    for mode in ("ffb", "fb"):
        cfg = replace(config(mode, 1e4, 1e4), theta_bar_f=2.0, eps_f=0.5, theta_bar_g=20.0,
                      eps_g=2.0, g_min=0.9)
        ctrl = AdaptiveFuzzyController(cfg, rule_base())
        for _ in range(3000):
            sig = rng.standard_normal(5) * np.array([0.1, 0.1, 0.1, 1.0, 1.0])
            out = ctrl.control(sig[0:1], sig[1:2], sig[2:3], sig[3:4], sig[4:5])
            assert out.g_hat_min_eig >= cfg.g_min - 1e-12
            ctrl.adapt(H)
            st = ctrl.get_state()
            assert float(np.sum(st["theta_f"] ** 2)) <= cfg.theta_bar_f
            assert float(np.sum(st["Theta_g"] ** 2)) <= cfg.theta_bar_g
            assert np.all(st["Theta_g"][:, 0, 0] >= cfg.g_min - 1e-12)


def test_mimo_shapes_and_symmetry() -> None:
    m = 2
    parts = [GaussianPartition((-1.0, 0.0, 1.0), 0.5) for _ in range(2 * m)]
    rb = ProductRuleBase(parts)
    cfg = AdaptiveFuzzyConfig(
        mode="ffb", m=m, Lam=2 * np.eye(m), K=5 * np.eye(m), psi=1.0, rho2=0.5,
        gamma_f=10.0, gamma_g=10.0, theta_bar_f=100.0, eps_f=10.0, theta_bar_g=1000.0,
        eps_g=100.0, g_min=0.5, G0=np.eye(m),
    )
    ctrl = AdaptiveFuzzyController(cfg, rb)
    assert ctrl.n_parameters == m * 81 + 81 * m * m
    rng = np.random.default_rng(0)
    for _ in range(50):
        v = rng.standard_normal((5, m))
        out = ctrl.control(*v)
        np.testing.assert_allclose(out.u, out.u_ff + out.u_hinf + out.u_damp)
        assert out.u.shape == (m,) and out.xi.shape == (81,)
        ctrl.adapt(1e-2)
    tg = ctrl.get_state()["Theta_g"]
    np.testing.assert_allclose(tg, np.transpose(tg, (0, 2, 1)), atol=1e-14)


@pytest.mark.parametrize("mode", ["ffb", "fb"])
def test_state_round_trip_bit_identical(mode: str) -> None:
    ctrl = AdaptiveFuzzyController(config(mode), rule_base())
    x, _ = simulate(ctrl, 300, np.array([0.05, 0.0]))
    state = ctrl.get_state()
    _, rec_a = simulate(ctrl, 200, x, k0=300)
    ctrl.set_state(state)
    _, rec_b = simulate(ctrl, 200, x, k0=300)
    for key in rec_a:
        np.testing.assert_array_equal(rec_a[key], rec_b[key])
    # A fresh controller restored from the snapshot behaves identically too.
    other = AdaptiveFuzzyController(config(mode), rule_base())
    other.set_state(state)
    _, rec_c = simulate(other, 200, x, k0=300)
    np.testing.assert_array_equal(rec_a["u"], rec_c["u"])


def test_get_state_is_deep_copy() -> None:
    ctrl = AdaptiveFuzzyController(config("ffb"), rule_base())
    st = ctrl.get_state()
    st["theta_f"][:] = 123.0
    assert np.all(ctrl.get_state()["theta_f"] == 0.0)
    assert not bool(st["has_last"])


def test_adapt_before_control_raises() -> None:
    ctrl = AdaptiveFuzzyController(config("ffb"), rule_base())
    with pytest.raises(ControllerError, match="before control"):
        ctrl.adapt(H)
    ctrl.control([0.0], [0.0], [0.0], [0.01], [0.0])
    ctrl.adapt(H)
    ctrl.reset()
    with pytest.raises(ControllerError):
        ctrl.adapt(H)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_input_raises(bad: float) -> None:
    ctrl = AdaptiveFuzzyController(config("ffb"), rule_base())
    with pytest.raises(ControllerError, match=r"input x\[0\] is not finite"):
        ctrl.control([0.0], [0.0], [0.0], [bad], [0.0])
    with pytest.raises(ControllerError, match=r"input xd_ddot\[0\] is not finite"):
        ctrl.control([0.0], [0.0], [bad], [0.0], [0.0])


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("mode", "ff"), ("m", 0), ("K", np.array([[-1.0]])), ("Lam", np.array([[0.0]])),
        ("gamma_f", -1.0), ("psi", float("nan")), ("eps_f", 0.0), ("theta_bar_f", 1.0),
        ("g_min", 0.0), ("G0", np.array([[0.4]])), ("theta_bar_g", 20.0),
    ],
)
def test_config_validation_names_field(field: str, value: object) -> None:
    cfg = replace(config("ffb"), **{field: value})
    with pytest.raises(ParameterError, match=field):
        AdaptiveFuzzyController(cfg, rule_base())


def test_rule_base_premise_count_checked() -> None:
    rb = ProductRuleBase([GaussianPartition((0.0, 1.0), 1.0)])
    with pytest.raises(ParameterError, match="premises"):
        AdaptiveFuzzyController(config("ffb"), rb)


def test_update_law_matches_regressor_form() -> None:
    """One Euler step away from the balls equals the unprojected laws (25)-(26)."""
    m = 2
    rb = ProductRuleBase([GaussianPartition((-1.0, 0.0, 1.0), 0.5) for _ in range(2 * m)])
    cfg = AdaptiveFuzzyConfig(
        mode="ffb", m=m, Lam=2 * np.eye(m), K=5 * np.eye(m), psi=0.0, rho2=0.0,
        gamma_f=3.0, gamma_g=2.0, theta_bar_f=100.0, eps_f=10.0, theta_bar_g=1000.0,
        eps_g=100.0, g_min=0.1, G0=2.0 * np.eye(m),
    )
    ctrl = AdaptiveFuzzyController(cfg, rb)
    xd, xdd, xddd = np.array([0.2, -0.1]), np.array([0.3, 0.0]), np.array([1.0, -2.0])
    out = ctrl.control(xd, xdd, xddd, np.array([0.1, 0.0]), np.array([0.0, 0.1]))
    np.testing.assert_allclose(out.u_ff, xddd / 2.0)  # theta_f = 0, G_hat = G0
    np.testing.assert_allclose(out.u_hinf, 5 * out.s)
    Yd = block_regressor(out.xi, m)
    h = 1e-3
    ctrl.adapt(h)
    st = ctrl.get_state()
    np.testing.assert_allclose(st["theta_f"], -h * 3.0 * Yd.T @ out.s, rtol=1e-12)
    su = np.outer(out.s, out.u_ff)
    expected = 2.0 * np.eye(m) - h * 2.0 * out.xi[:, None, None] * (0.5 * (su + su.T))
    np.testing.assert_allclose(st["Theta_g"], expected, rtol=1e-12)
