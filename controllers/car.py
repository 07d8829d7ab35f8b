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
from functools import cached_property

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

    @cached_property
    def _tables(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Rule index arrays, output-label masks (3 outputs, 3 labels, 45) and the sampled
        output sets (3, n_points); computed once per scheduler."""
        ix = np.array([list(_EX).index(r[0]) for r in RULES])
        iy = np.array([list(_EX).index(r[1]) for r in RULES])
        ip = np.array([list(_EF).index(r[2]) for r in RULES])
        labels = list(_OUT)
        masks = np.array([[[r[3 + j] == lab for r in RULES] for lab in labels] for j in range(3)])
        out_mf = np.array([gbell(self.universe, self.a_out, self.b, _OUT[lab]) for lab in labels])
        return ix, iy, ip, masks, out_mf, self.universe

    def _bell(self, x: float, a: float, c: float) -> float:
        return 1.0 / (1.0 + abs((x - c) / a) ** (2.0 * self.b))

    def firing(self, ex: float, ey: float, ephi: float) -> np.ndarray:
        """Rule strengths (45,) with AND = min."""
        x = min(abs(ex), 2.0)
        y = min(abs(ey), 2.0)
        f = min(abs(ephi), TWO_PI)
        ix, iy, ip = self._tables[:3]
        mx = np.array([self._bell(x, self.a_e, c) for c in _EX.values()])
        my = np.array([self._bell(y, self.a_e, c) for c in _EX.values()])
        mf = np.array([self._bell(f, self.a_phi, c) for c in _EF.values()])
        return np.minimum(np.minimum(mx[ix], my[iy]), mf[ip])

    def gains(self, ex: float, ey: float, ephi: float) -> np.ndarray:
        """``(kx, ky, kf)``: min implication, max aggregation, centroid defuzzification.

        The aggregation ``max_r min(w_r, mu_{L(r)}(z))`` is taken as
        ``max_L min(max_{r: L(r) = L} w_r, mu_L(z))`` over the three output labels
        (min is monotone, so both are equal exactly).
        """
        w = self.firing(ex, ey, ephi)
        masks, out_mf, z = self._tables[3:]
        strength = np.max(np.where(masks, w, 0.0), axis=2)  # (3 outputs, 3 labels)
        agg = np.max(np.minimum(strength[:, :, None], out_mf[None, :, :]), axis=1)  # (3, n_points)
        return np.array([centroid(z, agg[j]) for j in range(3)])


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
        """Torques (56) (2,); keeps the signals the adaptation needs.

        Written on floats (the law runs at 10 kHz; the 2x3 regressor products are
        cheaper unrolled than as numpy calls); :meth:`regressor` gives ``Y`` itself.
        """
        er, el = float(eta[0]), float(eta[1])
        cr, cl = float(eta_c[0]), float(eta_c[1])
        if not all(math.isfinite(v) for v in (er, el, cr, cl)):
            raise ControllerError("wheel speeds or commands are not finite")
        dr, dl = float(eta_c_dot[0]), float(eta_c_dot[1])
        tr, tl = er - cr, el - cl
        w = er - el
        p1, p2, p3 = (float(v) for v in self.p)
        t1, t2 = (float(v) for v in self.theta)
        ex = float(e[0])
        sk = math.sin(float(e[2])) / max(ky, 1e-9)
        # Y = [[dr, dl, w cl], [dl, dr, -w cr]]; g1 = [-ex, -sk], g2 = [-ex, sk]
        self._last = (tr, tl, dr, dl, w * cl, -w * cr, ex, sk)
        return np.array([-self.Kd * tr + dr * p1 + dl * p2 + w * cl * p3 - (-ex * t1 - sk * t2),
                         -self.Kd * tl + dl * p1 + dr * p2 - w * cr * p3 - (-ex * t1 + sk * t2)])

    def adapt(self, h: float) -> None:
        """Euler step of ``p_hat' = -C Y^T eta~`` and ``theta' = L (g1 eta~1 + g2 eta~2)``."""
        if not self.adapt_on or not hasattr(self, "_last"):
            return
        tr, tl, dr, dl, y13, y23, ex, sk = self._last
        c, lg = h * self.C, h * self.L
        self.p = self.p - c * np.array([dr * tr + dl * tl, dl * tr + dr * tl, y13 * tr + y23 * tl])
        self.theta = self.theta + lg * np.array([-ex * tr - ex * tl, -sk * tr + sk * tl])
