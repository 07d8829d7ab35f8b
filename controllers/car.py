"""Seed 002: fuzzy-scheduled kinematic control, adaptive kinematics and backstepping torques.

Kinematic law (24): with ``e = R(phi)(qr - q)``, ``uc = ur cos e_phi + kx ex``,
``vc = vr + ur (ky ey + kf sin e_phi)``. The gains come from the fuzzy scheduler of §3.3
(45 Mamdani rules on |ex|, |ey|, |e_phi|; generalized bell sets; AND = min, implication
= min, aggregation = max, centroid), from constants (65) or from the linear law (66).
Adaptive kinematics (41): ``a' = gamma ex uc``, ``b' = delta vc sin(e_phi) / ky``; wheel
commands (48): ``eta_c = [[a, b], [a, -b]] [uc, vc]`` (a ~ 1/r, b ~ b/r).
Torque law (56), signs as seed-models §3.5 derives from ``V2``.

The scheduler's inference (:func:`scheduler_firing`, :func:`scheduler_gains`, the bell
sets :func:`bell` and the centroid :func:`centroid`), the kinematic law
(:func:`tracking_error_into`, :func:`kinematic_speeds`, :func:`wheel_commands_into`,
:func:`adapt_kinematics`, composed per controller step by :func:`kinematic_controller_step`)
and the torque law with its adaptation (:func:`backstepping_torque`,
:func:`backstepping_adapt`) are compiled kernels (:mod:`controllers.jit`); the functions and
classes below hold their parameters and state and call them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .errors import ControllerError, ParameterError
from .jit import kernel
from .linalg import pairwise_sum

__all__ = ["centroid", "gbell", "bell", "FuzzyGainScheduler", "constant_gains", "linear_gains", "tracking_error",
           "kinematic_commands", "AdaptiveKinematics", "BacksteppingTorque", "RULES", "scheduler_firing",
           "scheduler_gains", "backstepping_torque", "backstepping_adapt", "tracking_error_into", "kinematic_speeds",
           "wheel_commands_into", "adapt_kinematics", "kinematic_controller_step"]

TWO_PI = 2.0 * math.pi


@kernel
def bell(x: float, a: float, b: float, c: float) -> float:
    """Generalized bell ``1 / (1 + |(x - c)/a|^(2b))`` (MathWorks gbellmf) at one point."""
    return 1.0 / (1.0 + abs((x - c) / a) ** (2.0 * b))


@kernel
def _gbell_into(x: np.ndarray, a: float, b: float, c: float, out: np.ndarray) -> None:
    for i in range(x.shape[0]):
        out[i] = bell(x[i], a, b, c)


def gbell(x: np.ndarray | float, a: float, b: float, c: float) -> np.ndarray:
    """:func:`bell` elementwise: an array of the shape of ``x``."""
    xa = np.asarray(x, dtype=float)
    flat = np.ascontiguousarray(xa.ravel())
    out = np.empty_like(flat)
    _gbell_into(flat, float(a), float(b), float(c), out)
    return out.reshape(xa.shape)


@kernel
def centroid(z: np.ndarray, mu: np.ndarray) -> float:
    """Centroid of the piecewise-linear membership ``mu(z)``, shapes (n,) (exact integrals per
    segment, as scikit-fuzzy's ``defuzz(..., "centroid")``); the midpoint of ``z`` if ``mu`` is 0.

    Per segment ``dz = z[i+1] - z[i]``: area ``dz (mu_i + mu_i+1) / 2`` and first moment
    ``dz (z_i (mu_i + mu_i+1) / 2 + dz (mu_i + 2 mu_i+1) / 6)``, each summed pairwise
    (:func:`controllers.linalg.pairwise_sum`, as numpy's ``sum``).
    """
    n = z.shape[0] - 1
    area, moment = np.empty(n), np.empty(n)
    for i in range(n):
        dz = z[i + 1] - z[i]
        y1, y2 = mu[i], mu[i + 1]
        area[i] = 0.5 * dz * (y1 + y2)
        moment[i] = dz * (z[i] * (y1 + y2) / 2.0 + dz * (y1 + 2.0 * y2) / 6.0)
    total = pairwise_sum(area)
    return pairwise_sum(moment) / total if total > 0 else 0.5 * (z[0] + z[n])


@kernel
def scheduler_firing(ex: float, ey: float, ephi: float, a_e: float, a_phi: float, b: float, c_e: np.ndarray,
                     c_phi: np.ndarray, ix: np.ndarray, iy: np.ndarray, ip: np.ndarray, w: np.ndarray) -> None:
    """Rule strengths of the scheduler (§3.3) with AND = min, into ``w`` (r,).

    Parameters
    ----------
    ex, ey, ephi : float
        Tracking error; ``|ex|``, ``|ey|`` saturate at 2 m, ``|e_phi|`` at 2 pi.
    a_e, a_phi, b : float
        Bell widths of the error sets and of the angle sets, bell exponent.
    c_e : ndarray, shape (3,)
        Centres of S/M/H on ``|ex|``, ``|ey|``.
    c_phi : ndarray, shape (5,)
        Centres of S1/M1/OPP/M2/S2 on ``|e_phi|``.
    ix, iy, ip : ndarray of int, shape (r,)
        Set of each rule on each premise.
    w : ndarray, shape (r,)
        Output: ``min(mu_ix(|ex|), mu_iy(|ey|), mu_ip(|e_phi|))``.
    """
    x = min(abs(ex), 2.0)
    y = min(abs(ey), 2.0)
    f = min(abs(ephi), 2.0 * math.pi)
    mx, my, mf = np.empty(c_e.shape[0]), np.empty(c_e.shape[0]), np.empty(c_phi.shape[0])
    for k in range(c_e.shape[0]):
        mx[k] = bell(x, a_e, b, c_e[k])
        my[k] = bell(y, a_e, b, c_e[k])
    for k in range(c_phi.shape[0]):
        mf[k] = bell(f, a_phi, b, c_phi[k])
    for r in range(w.shape[0]):
        w[r] = min(min(mx[ix[r]], my[iy[r]]), mf[ip[r]])


@kernel
def scheduler_gains(ex: float, ey: float, ephi: float, a_e: float, a_phi: float, b: float, c_e: np.ndarray,
                    c_phi: np.ndarray, ix: np.ndarray, iy: np.ndarray, ip: np.ndarray, label: np.ndarray,
                    out_mf: np.ndarray, z: np.ndarray, out: np.ndarray) -> None:
    """``(kx, ky, kf)`` of the scheduler into ``out`` (3,): min implication, max aggregation, centroid.

    The aggregation ``max_r min(w_r, mu_{L(r)}(z))`` is taken as
    ``max_L min(max_{r: L(r) = L} w_r, mu_L(z))`` over the output labels (min is monotone,
    so both are equal exactly). ``label`` (3, r) is the output label of each rule per
    output, ``out_mf`` (labels, n) the sampled output sets on the universe ``z`` (n,); the
    other parameters as :func:`scheduler_firing`.
    """
    n_rules = ix.shape[0]
    n_labels, n = out_mf.shape
    w = np.empty(n_rules)
    scheduler_firing(ex, ey, ephi, a_e, a_phi, b, c_e, c_phi, ix, iy, ip, w)
    strength = np.empty(n_labels)
    agg = np.empty(n)
    for j in range(3):
        for lab in range(n_labels):
            strength[lab] = 0.0
        for r in range(n_rules):
            lab = label[j, r]
            if w[r] > strength[lab]:
                strength[lab] = w[r]
        for k in range(n):
            m = min(strength[0], out_mf[0, k])
            for lab in range(1, n_labels):
                m = max(m, min(strength[lab], out_mf[lab, k]))
            agg[k] = m
        out[j] = centroid(z, agg)


@kernel
def backstepping_torque(eta: np.ndarray, eta_c: np.ndarray, eta_c_dot: np.ndarray, e: np.ndarray, ky: float,
                        p: np.ndarray, theta: np.ndarray, Kd: float, last: np.ndarray, tau: np.ndarray) -> bool:
    """Torques (56) ``tau = -Kd eta~ + Y p_hat - (dV1/dq S_hat)^T`` into ``tau`` (2,).

    With ``eta~ = eta - eta_c``, ``Y = [[dr, dl, w cl], [dl, dr, -w cr]]`` (``w = wr - wl``,
    ``eta_c' = (dr, dl)``), ``g1 = [-ex, -sk]``, ``g2 = [-ex, sk]``, ``sk = sin(e_phi) / ky``.

    Parameters
    ----------
    eta, eta_c, eta_c_dot : ndarray, shape (2,)
        Wheel speeds, their commands and the commands' derivative.
    e : ndarray, shape (3,)
        Kinematic tracking error.
    ky : float
        Kinematic gain (at least 1e-9 is used).
    p, theta : ndarray, shapes (3,), (2,)
        Adapted dynamic and kinematic parameters.
    Kd : float
        Velocity-error gain.
    last : ndarray, shape (8,)
        Output: ``[eta~r, eta~l, dr, dl, Y13, Y23, ex, sk]``, what :func:`backstepping_adapt` needs.
    tau : ndarray, shape (2,)
        Output: the torques.

    Returns
    -------
    bool
        False (nothing written) when a wheel speed or command is not finite.
    """
    er, el = eta[0], eta[1]
    cr, cl = eta_c[0], eta_c[1]
    if not (math.isfinite(er) and math.isfinite(el) and math.isfinite(cr) and math.isfinite(cl)):
        return False
    dr, dl = eta_c_dot[0], eta_c_dot[1]
    tr, tl = er - cr, el - cl
    w = er - el
    p1, p2, p3 = p[0], p[1], p[2]
    t1, t2 = theta[0], theta[1]
    ex = e[0]
    sk = math.sin(e[2]) / max(ky, 1e-9)
    last[0], last[1], last[2], last[3] = tr, tl, dr, dl
    last[4], last[5], last[6], last[7] = w * cl, -w * cr, ex, sk
    tau[0] = -Kd * tr + dr * p1 + dl * p2 + w * cl * p3 - (-ex * t1 - sk * t2)
    tau[1] = -Kd * tl + dl * p1 + dr * p2 - w * cr * p3 - (-ex * t1 + sk * t2)
    return True


@kernel
def backstepping_adapt(last: np.ndarray, C: float, L: float, h: float, p: np.ndarray, theta: np.ndarray) -> None:
    """Euler step of ``p_hat' = -C Y^T eta~`` and ``theta' = L (g1 eta~1 + g2 eta~2)``, in place.

    ``last`` (8,) as written by :func:`backstepping_torque`; ``p`` (3,), ``theta`` (2,).
    """
    tr, tl, dr, dl, y13, y23, ex, sk = last[0], last[1], last[2], last[3], last[4], last[5], last[6], last[7]
    c, lg = h * C, h * L
    p[0] = p[0] - c * (dr * tr + dl * tl)
    p[1] = p[1] - c * (dl * tr + dr * tl)
    p[2] = p[2] - c * (y13 * tr + y23 * tl)
    theta[0] = theta[0] + lg * (-ex * tr - ex * tl)
    theta[1] = theta[1] + lg * (-sk * tr + sk * tl)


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
    def _tables(self) -> tuple[np.ndarray, ...]:
        """The kernels' tables, computed once per scheduler: centres of the error and angle
        sets (3,), (5,); set of each rule per premise (45,) x 3; output label of each rule
        per output (3, 45); the sampled output sets (3, n_points) and the universe (n_points,)."""
        c_e = np.array(list(_EX.values()))
        c_phi = np.array(list(_EF.values()))
        ix = np.array([list(_EX).index(r[0]) for r in RULES], dtype=np.int64)
        iy = np.array([list(_EX).index(r[1]) for r in RULES], dtype=np.int64)
        ip = np.array([list(_EF).index(r[2]) for r in RULES], dtype=np.int64)
        labels = list(_OUT)
        label = np.array([[labels.index(r[3 + j]) for r in RULES] for j in range(3)], dtype=np.int64)
        z = self.universe
        out_mf = np.array([gbell(z, self.a_out, self.b, _OUT[lab]) for lab in labels])
        return c_e, c_phi, ix, iy, ip, label, out_mf, z

    def kernel_arguments(self) -> tuple:
        """``(a_e, a_phi, b, c_e, c_phi, ix, iy, ip, label, out_mf, z)``: what
        :func:`scheduler_gains` and :func:`kinematic_controller_step` take after the errors."""
        return (self.a_e, self.a_phi, self.b, *self._tables)

    def firing(self, ex: float, ey: float, ephi: float) -> np.ndarray:
        """Rule strengths (45,) with AND = min (:func:`scheduler_firing`)."""
        c_e, c_phi, ix, iy, ip = self._tables[:5]
        w = np.empty(len(RULES))
        scheduler_firing(float(ex), float(ey), float(ephi), self.a_e, self.a_phi, self.b, c_e, c_phi, ix, iy, ip, w)
        return w

    def gains_into(self, ex: float, ey: float, ephi: float, out: np.ndarray) -> None:
        """:func:`scheduler_gains` into ``out`` (3,)."""
        scheduler_gains(ex, ey, ephi, self.a_e, self.a_phi, self.b, *self._tables, out)

    def gains(self, ex: float, ey: float, ephi: float) -> np.ndarray:
        """``(kx, ky, kf)`` (3,): min implication, max aggregation, centroid defuzzification."""
        out = np.empty(3)
        self.gains_into(float(ex), float(ey), float(ephi), out)
        return out


@kernel
def tracking_error_into(qr: np.ndarray, q: np.ndarray, e: np.ndarray) -> None:
    """``e = R(phi)(qr - q)`` into ``e`` (3,), ``R = [[c, s, 0], [-s, c, 0], [0, 0, 1]]``; e_phi not wrapped.

    Parameters
    ----------
    qr, q : ndarray, shape (3,)
        Reference and fed-back pose x (m), y (m), phi (rad).
    e : ndarray, shape (3,)
        Output: ``[ex, ey, e_phi]``.
    """
    c, s = math.cos(q[2]), math.sin(q[2])
    d0, d1, d2 = qr[0] - q[0], qr[1] - q[1], qr[2] - q[2]
    e[0] = c * d0 + s * d1
    e[1] = -s * d0 + c * d1
    e[2] = d2


@kernel
def kinematic_speeds(e: np.ndarray, ur: float, vr: float, kx: float, ky: float, kf: float) -> tuple[float, float]:
    """Kinematic law (24): ``uc = ur cos e_phi + kx ex``, ``vc = vr + ur (ky ey + kf sin e_phi)``."""
    return ur * math.cos(e[2]) + kx * e[0], vr + ur * (ky * e[1] + kf * math.sin(e[2]))


@kernel
def wheel_commands_into(a: float, b: float, uc: float, vc: float, eta_c: np.ndarray) -> None:
    """Wheel-speed commands (48) ``eta_c = [a uc + b vc, a uc - b vc]`` into ``eta_c`` (2,)."""
    eta_c[0] = a * uc + b * vc
    eta_c[1] = a * uc - b * vc


@kernel
def adapt_kinematics(a: float, b: float, gamma: float, delta: float, e: np.ndarray, uc: float, vc: float,
                     ky: float, h: float) -> tuple[float, float]:
    """One Euler step of (41): ``a' = gamma ex uc``, ``b' = delta vc sin(e_phi) / ky`` (b held
    while ``ky <= 1e-9``); returns the new ``(a, b)``."""
    a = a + h * gamma * e[0] * uc
    if ky > 1e-9:
        b = b + h * delta * vc * math.sin(e[2]) / ky
    return a, b


@kernel
def kinematic_controller_step(
    q: np.ndarray, qr: np.ndarray, ur: float, vr: float, mode: int, k: float,
    a_e: float, a_phi: float, b_set: float, c_e: np.ndarray, c_phi: np.ndarray, ix: np.ndarray, iy: np.ndarray,
    ip: np.ndarray, label: np.ndarray, out_mf: np.ndarray, z: np.ndarray,
    ab: np.ndarray, gamma: float, delta: float, last: np.ndarray, h: float,
    e: np.ndarray, gains: np.ndarray, eta_c: np.ndarray, uv: np.ndarray,
) -> bool:
    """One step of the kinematic controller: (41) over ``h`` with the last control, then
    (24) with the gains of ``mode`` and (48).

    Parameters
    ----------
    q, qr : ndarray, shape (3,)
        Fed-back and reference pose.
    ur, vr : float
        Reference linear (m/s) and angular (rad/s) speed.
    mode : int
        0: the fuzzy scheduler (:func:`scheduler_gains`, tables ``c_e .. z`` and set
        parameters ``a_e, a_phi, b_set``); 1: constant gains ``k`` (65); 2: linear gains
        ``k |e_i|`` (66).
    ab : ndarray, shape (2,)
        Estimates ``[a, b]`` (updated in place).
    gamma, delta : float
        Adaptation gains of (41).
    last : ndarray, shape (6,)
        ``[ex, ey, e_phi, uc, vc, ky]`` of the last control (updated in place).
    h : float
        Step since the last control, s; 0: no adaptation (the first control).
    e, gains, eta_c, uv : ndarray, shapes (3,), (3,), (2,), (2,)
        Output: tracking error, gains in use, wheel commands, ``[uc, vc]``; written only
        when the commands are finite.

    Returns
    -------
    bool
        The commands are finite (else nothing but ``ab`` changed).
    """
    if h > 0.0:
        ab[0], ab[1] = adapt_kinematics(ab[0], ab[1], gamma, delta, last[0:3], last[3], last[4], last[5], h)
    e_new = np.empty(3)
    tracking_error_into(qr, q, e_new)
    g = np.empty(3)
    if mode == 0:
        scheduler_gains(e_new[0], e_new[1], e_new[2], a_e, a_phi, b_set, c_e, c_phi, ix, iy, ip, label, out_mf, z,
                        g)
    elif mode == 1:
        g[0], g[1], g[2] = k, k, k
    else:
        for i in range(3):
            g[i] = k * abs(e_new[i])
    uc, vc = kinematic_speeds(e_new, ur, vr, g[0], g[1], g[2])
    cmd = np.empty(2)
    wheel_commands_into(ab[0], ab[1], uc, vc, cmd)
    if not (math.isfinite(cmd[0]) and math.isfinite(cmd[1])):
        return False
    for i in range(3):
        e[i] = e_new[i]
        gains[i] = g[i]
        last[i] = e_new[i]
    eta_c[0], eta_c[1] = cmd[0], cmd[1]
    uv[0], uv[1] = uc, vc
    last[3], last[4], last[5] = uc, vc, g[1]
    return True


def constant_gains(ex: float, ey: float, ephi: float, k: float = 5.0) -> np.ndarray:
    """Constant gains (65)."""
    return np.array([k, k, k])


def linear_gains(ex: float, ey: float, ephi: float, k: float = 5.0) -> np.ndarray:
    """Linear gains (66): ``[k |ex|, k |ey|, k |e_phi|]``."""
    return k * np.abs(np.array([ex, ey, ephi]))


def tracking_error(qr: np.ndarray, q: np.ndarray) -> np.ndarray:
    """``e = R(phi)(qr - q)`` (3,) (:func:`tracking_error_into`)."""
    e = np.empty(3)
    tracking_error_into(np.ascontiguousarray(qr, dtype=float), np.ascontiguousarray(q, dtype=float), e)
    return e


def kinematic_commands(e: np.ndarray, ur: float, vr: float, k: np.ndarray) -> tuple[float, float]:
    """Kinematic law (24): ``uc, vc`` (:func:`kinematic_speeds`)."""
    kx, ky, kf = (float(v) for v in k)
    uc, vc = kinematic_speeds(np.ascontiguousarray(e, dtype=float), float(ur), float(vr), kx, ky, kf)
    return float(uc), float(vc)


class AdaptiveKinematics:
    """Adaptive kinematic parameters (41) and wheel-speed commands (48)."""

    def __init__(self, a0: float, b0: float, gamma: float = 0.005, delta: float = 20.75) -> None:
        if not (a0 > 0 and b0 > 0):
            raise ParameterError("initial estimates a0, b0 must be > 0")
        self.a, self.b, self.gamma, self.delta = float(a0), float(b0), float(gamma), float(delta)

    def commands(self, uc: float, vc: float) -> np.ndarray:
        """``eta_c = [a uc + b vc, a uc - b vc]`` (48) (:func:`wheel_commands_into`)."""
        eta_c = np.empty(2)
        wheel_commands_into(self.a, self.b, float(uc), float(vc), eta_c)
        return eta_c

    def adapt(self, e: np.ndarray, uc: float, vc: float, ky: float, h: float) -> None:
        """Euler step of (41) (:func:`adapt_kinematics`)."""
        a, b = adapt_kinematics(self.a, self.b, self.gamma, self.delta, np.ascontiguousarray(e, dtype=float),
                                float(uc), float(vc), float(ky), float(h))
        self.a, self.b = float(a), float(b)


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
        #: the signals of the last torque the adaptation needs (8,) (see :func:`backstepping_torque`)
        self.last = np.zeros(8)
        #: False until a torque has been computed (the adaptation waits for it)
        self.has_last = False

    @staticmethod
    def regressor(eta: np.ndarray, eta_c: np.ndarray, eta_c_dot: np.ndarray) -> np.ndarray:
        """``Y`` (2, 3) with ``Y p = Mbar eta_c' + Vbar eta_c``."""
        w = eta[0] - eta[1]
        return np.array([[eta_c_dot[0], eta_c_dot[1], w * eta_c[1]],
                         [eta_c_dot[1], eta_c_dot[0], -w * eta_c[0]]])

    def torque(self, eta: np.ndarray, eta_c: np.ndarray, eta_c_dot: np.ndarray, e: np.ndarray,
               ky: float) -> np.ndarray:
        """Torques (56) (2,) (:func:`backstepping_torque`); keeps the signals the adaptation needs.

        Raises
        ------
        ControllerError
            A wheel speed or command is not finite.
        """
        tau = np.empty(2)
        f = np.ascontiguousarray
        if not backstepping_torque(f(eta, dtype=float), f(eta_c, dtype=float), f(eta_c_dot, dtype=float),
                                   f(e, dtype=float), float(ky), self.p, self.theta, self.Kd, self.last, tau):
            raise ControllerError("wheel speeds or commands are not finite")
        self.has_last = True
        return tau

    def adapt(self, h: float) -> None:
        """Euler step of ``p_hat' = -C Y^T eta~``, ``theta' = L (g1 eta~1 + g2 eta~2)`` (:func:`backstepping_adapt`)."""
        if not self.adapt_on or not self.has_last:
            return
        backstepping_adapt(self.last, self.C, self.L, float(h), self.p, self.theta)
