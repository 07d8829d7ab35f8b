"""Seed 002: fuzzy-scheduled kinematic control, adaptive kinematics and backstepping torques.

Kinematic law (24): with ``e = R(phi)(qr - q)``, ``uc = ur cos e_phi + kx ex``,
``vc = vr + ur (ky ey + kf sin e_phi)``. The gains come from the fuzzy scheduler of §3.3
(45 Mamdani rules on |ex|, |ey|, |e_phi|; generalized bell sets; AND = min, implication
= min, aggregation = max, centroid), from constants (65) or from the linear law (66).
Adaptive kinematics (41): ``a' = gamma ex uc``, ``b' = delta vc sin(e_phi) / ky``; wheel
commands (48): ``eta_c = [[a, b], [a, -b]] [uc, vc]`` (a ~ 1/r, b ~ b/r).
Torque law (56), signs as seed-models §3.5 derives from ``V2``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import ControllerError, ParameterError

__all__ = ["centroid", "gbell", "FuzzyGainScheduler", "constant_gains", "linear_gains", "tracking_error",
           "kinematic_commands", "AdaptiveKinematics", "BacksteppingTorque", "RULES"]

TWO_PI = 2.0 * math.pi


def gbell(x: np.ndarray | float, a: float, b: float, c: float) -> np.ndarray:
    """Generalized bell ``1 / (1 + |(x - c)/a|^(2b))`` (MathWorks gbellmf)."""
    return 1.0 / (1.0 + np.abs((np.asarray(x, dtype=float) - c) / a) ** (2.0 * b))


_EX = {"S": 0.0, "M": 1.0, "H": 2.0}
_EF = {"S1": 0.0, "M1": math.pi / 2, "OPP": math.pi, "M2": 3 * math.pi / 2, "S2": TWO_PI}
_OUT = {"S": 0.0, "M": 5.0, "H": 10.0}
_PAIR_NEAR = {"SS": "SS", "SM": "SM", "SH": "MH", "MS": "MS", "MM": "MM", "MH": "MH", "HS": "HM", "HM": "HM",
              "HH": "HH"}
_PAIR_FAR = {**_PAIR_NEAR, "SS": "MM", "SM": "MM", "MS": "MM"}
_KF = {"S1": "S", "S2": "S", "M1": "M", "M2": "M", "OPP": "H"}


def _rules() -> list[tuple[str, str, str, str, str, str]]:
    rules = []
    for ef in ("S1", "M1", "OPP", "M2", "S2"):
        table = _PAIR_NEAR if ef in ("S1", "S2") else _PAIR_FAR
        for ex in "SMH":
            for ey in "SMH":
                kx, ky = table[ex + ey]
                rules.append((ex, ey, ef, kx, ky, _KF[ef]))
    return rules


#: the 45 rules (Ex, Ey, Ef) -> (Kx, Ky, Kf) of seed 002 §3.3 (seed-models reconstruction)
RULES = _rules()


@dataclass(frozen=True)
class FuzzyGainScheduler:
    """Mamdani gain scheduler of seed 002 §3.3 (GUESS universes, seed-models §3.3).

    Inputs |ex|, |ey| in [0, 2] m (saturated above), |e_phi| in [0, 2 pi]; sets S/M/H at
    0/1/2 (a = 0.5, b = 2) and S1/M1/OPP/M2/S2 at 0, pi/2, pi, 3pi/2, 2pi (a = pi/4, b = 2);
    outputs on [0, 10] with S/M/H at 0/5/10 (a = 2.5, b = 2), centroid of the aggregated set
    sampled at ``n_points`` (piecewise linear between samples).
    """

    a_e: float = 0.5
    a_phi: float = math.pi / 4
    a_out: float = 2.5
    b: float = 2.0
    n_points: int = 201

    @property
    def universe(self) -> np.ndarray:
        return np.linspace(0.0, 10.0, self.n_points)

    def firing(self, ex: float, ey: float, ephi: float) -> np.ndarray:
        """Rule strengths (45,) with AND = min."""
        x = min(abs(ex), 2.0)
        y = min(abs(ey), 2.0)
        f = min(abs(ephi), TWO_PI)
        mx = {k: float(gbell(x, self.a_e, self.b, c)) for k, c in _EX.items()}
        my = {k: float(gbell(y, self.a_e, self.b, c)) for k, c in _EX.items()}
        mf = {k: float(gbell(f, self.a_phi, self.b, c)) for k, c in _EF.items()}
        return np.array([min(mx[r[0]], my[r[1]], mf[r[2]]) for r in RULES])

    def gains(self, ex: float, ey: float, ephi: float) -> np.ndarray:
        """``(kx, ky, kf)``: min implication, max aggregation, centroid defuzzification."""
        w = self.firing(ex, ey, ephi)
        z = self.universe
        out_mf = {k: gbell(z, self.a_out, self.b, c) for k, c in _OUT.items()}
        gains = np.zeros(3)
        for j in range(3):
            agg = np.zeros_like(z)
            for wr, r in zip(w, RULES, strict=True):
                agg = np.maximum(agg, np.minimum(wr, out_mf[r[3 + j]]))
            gains[j] = centroid(z, agg)
        return gains


def centroid(z: np.ndarray, mu: np.ndarray) -> float:
    """Centroid of the piecewise-linear membership ``mu(z)`` (exact integrals per segment,
    as scikit-fuzzy's ``defuzz(..., "centroid")``); the midpoint of ``z`` if ``mu`` is 0."""
    dz = np.diff(z)
    y1, y2 = mu[:-1], mu[1:]
    area = 0.5 * dz * (y1 + y2)
    moment = dz * (z[:-1] * (y1 + y2) / 2.0 + dz * (y1 + 2.0 * y2) / 6.0)
    total = float(area.sum())
    return float(moment.sum() / total) if total > 0 else float(0.5 * (z[0] + z[-1]))


def constant_gains(ex: float, ey: float, ephi: float, k: float = 5.0) -> np.ndarray:
    """Constant gains (65)."""
    return np.array([k, k, k])


def linear_gains(ex: float, ey: float, ephi: float, k: float = 5.0) -> np.ndarray:
    """Linear gains (66): ``[k |ex|, k |ey|, k |e_phi|]``."""
    return k * np.abs(np.array([ex, ey, ephi]))


def tracking_error(qr: np.ndarray, q: np.ndarray) -> np.ndarray:
    """``e = R(phi)(qr - q)`` (3,), ``R = [[c, s, 0], [-s, c, 0], [0, 0, 1]]``; e_phi not wrapped."""
    c, s = math.cos(q[2]), math.sin(q[2])
    d = np.asarray(qr) - np.asarray(q)
    return np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1], d[2]])


def kinematic_commands(e: np.ndarray, ur: float, vr: float, k: np.ndarray) -> tuple[float, float]:
    """Kinematic law (24): ``uc, vc``."""
    kx, ky, kf = k
    return ur * math.cos(e[2]) + kx * e[0], vr + ur * (ky * e[1] + kf * math.sin(e[2]))


class AdaptiveKinematics:
    """Adaptive kinematic parameters (41) and wheel-speed commands (48)."""

    def __init__(self, a0: float, b0: float, gamma: float = 0.005, delta: float = 20.75) -> None:
        if not (a0 > 0 and b0 > 0):
            raise ParameterError("initial estimates a0, b0 must be > 0")
        self.a, self.b, self.gamma, self.delta = float(a0), float(b0), float(gamma), float(delta)

    def commands(self, uc: float, vc: float) -> np.ndarray:
        """``eta_c = [a uc + b vc, a uc - b vc]`` (48)."""
        return np.array([self.a * uc + self.b * vc, self.a * uc - self.b * vc])

    def adapt(self, e: np.ndarray, uc: float, vc: float, ky: float, h: float) -> None:
        """Euler step of (41)."""
        self.a += h * self.gamma * e[0] * uc
        if ky > 1e-9:
            self.b += h * self.delta * vc * math.sin(e[2]) / ky


class BacksteppingTorque:
    """Adaptive backstepping torque law (56) (Fukao et al.), seed-models §3.5.

    ``tau = -Kd eta~ + Y p_hat - (dV1/dq S_hat)^T`` with ``eta~ = eta - eta_c``,
    ``p_hat' = -C Y^T eta~``, ``theta_i' = L_i (dV1/dq S_i)^T eta~_i``.
    """

    def __init__(self, p0: np.ndarray, theta0: np.ndarray, Kd: float = 5.0, C: float = 5.0, L: float = 0.01,
                 adapt: bool = True) -> None:
        self.p = np.array(p0, dtype=float)
        self.theta = np.array(theta0, dtype=float)  # [r/2, r/(2b)] estimates, shape (2,)
        self.Kd, self.C, self.L, self.adapt_on = float(Kd), float(C), float(L), bool(adapt)

    @staticmethod
    def regressor(eta: np.ndarray, eta_c: np.ndarray, eta_c_dot: np.ndarray) -> np.ndarray:
        """``Y`` (2, 3) with ``Y p = Mbar eta_c' + Vbar eta_c``."""
        w = eta[0] - eta[1]
        return np.array([[eta_c_dot[0], eta_c_dot[1], w * eta_c[1]],
                         [eta_c_dot[1], eta_c_dot[0], -w * eta_c[0]]])

    def torque(self, eta: np.ndarray, eta_c: np.ndarray, eta_c_dot: np.ndarray, e: np.ndarray,
               ky: float) -> np.ndarray:
        """Torques (56) (2,), and the signals the adaptation needs."""
        if not (np.all(np.isfinite(eta)) and np.all(np.isfinite(eta_c))):
            raise ControllerError("wheel speeds or commands are not finite")
        eta_t = eta - eta_c
        Y = self.regressor(eta, eta_c, eta_c_dot)
        ky = max(ky, 1e-9)
        g1 = np.array([-e[0], -math.sin(e[2]) / ky])  # (dV1/dq) S1 / theta-weighted rows
        g2 = np.array([-e[0], math.sin(e[2]) / ky])
        feedback = np.array([g1 @ self.theta, g2 @ self.theta])
        self._last = (eta_t, Y, g1, g2)
        return -self.Kd * eta_t + Y @ self.p - feedback

    def adapt(self, h: float) -> None:
        if not self.adapt_on or not hasattr(self, "_last"):
            return
        eta_t, Y, g1, g2 = self._last
        self.p = self.p - h * self.C * (Y.T @ eta_t)
        self.theta = self.theta + h * self.L * (g1 * eta_t[0] + g2 * eta_t[1])
