"""Two-link planar arm with joint friction (seed 001 Example 2; seed-models §2.4).

``M(q) q'' + C(q, q') q' + g(q) + F(q') = tau + d`` with::

    M = [[p1 + p2 + 2 p3 cos q2, p2 + p3 cos q2], [p2 + p3 cos q2, p2]]
    C = p3 sin q2 [[-q2', -(q1' + q2')], [q1', 0]]
    g = [p4 g cos q1 + p5 g cos(q1 + q2), p5 g cos(q1 + q2)]
    F = Fv q' + (Fc + (Fs - Fc) exp(-(q'/vs)^2)) sgn(q')     (viscous, Coulomb, Stribeck)

``M' - 2C`` is skew-symmetric; the total energy ``1/2 q'^T M q' + P(q)`` with
``P = p4 g sin q1 + p5 g sin(q1 + q2)`` is conserved when friction, torque and
disturbance vanish. In seed 001's form ``q'' = f(q, q') + G(q) u + w`` with ``G = M^-1``.

Every equation is a compiled kernel (see :mod:`controllers.jit`) on the packed parameter
vector ``A = [p1..p5, g, Fv1, Fv2, Fc1, Fc2, Fs1, Fs2, vs]`` (:meth:`ArmParams.packed`);
the functions taking an :class:`ArmParams` call them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from fuzzycosim.controllers.jit import kernel
from fuzzycosim.controllers.linalg import solve, solve2
from fuzzycosim.fmus.common.integrate import rk4_stage, rk4_update

__all__ = ["ArmParams", "mass_matrix", "coriolis", "gravity", "friction", "rhs", "energy",
           "integrate_switching", "arm_integrate", "arm_outputs"]


@dataclass(frozen=True)
class ArmParams:
    """Parameters of the arm (defaults: seed-models §2.4, GUESS values).

    Attributes
    ----------
    p : ndarray, shape (5,)
        Lumped inertial parameters [p1, p2, p3] (kg m^2) and [p4, p5] (kg m).
    g : float
        Gravitational acceleration, m/s^2.
    Fv, Fc, Fs : ndarray, shape (2,)
        Viscous (N m s/rad), Coulomb and static (Stribeck) friction (N m) per joint.
    vs : float
        Stribeck velocity, rad/s.
    """

    p: np.ndarray = field(default_factory=lambda: np.array([2.9, 0.76, 0.87, 3.04, 0.87]))
    g: float = 9.8
    Fv: np.ndarray = field(default_factory=lambda: np.array([2.0, 2.0]))
    Fc: np.ndarray = field(default_factory=lambda: np.array([1.0, 1.0]))
    Fs: np.ndarray = field(default_factory=lambda: np.array([1.5, 1.5]))
    vs: float = 0.1

    def packed(self) -> np.ndarray:
        """``A = [p1..p5, g, Fv1, Fv2, Fc1, Fc2, Fs1, Fs2, vs]``, shape (13,), for the kernels."""
        return np.concatenate([np.ravel(self.p), [self.g], np.ravel(self.Fv), np.ravel(self.Fc),
                               np.ravel(self.Fs), [self.vs]]).astype(float)


def mass_matrix(q: np.ndarray, a: ArmParams) -> np.ndarray:
    """Inertia matrix ``M(q)``, shape (2, 2), symmetric positive definite."""
    return _mass(float(q[0]), float(q[1]), a.packed())


def coriolis(q: np.ndarray, qd: np.ndarray, a: ArmParams) -> np.ndarray:
    """Coriolis/centrifugal matrix ``C(q, q')``, shape (2, 2)."""
    return _coriolis(float(q[1]), float(qd[0]), float(qd[1]), a.packed())


def gravity(q: np.ndarray, a: ArmParams) -> np.ndarray:
    """Gravity torques ``g(q)``, shape (2,), N m."""
    return np.array(_gravity(float(q[0]), float(q[1]), a.packed()))


def friction(qd: np.ndarray, a: ArmParams) -> np.ndarray:
    """Joint friction ``F(q')``: viscous + Coulomb + Stribeck, shape (2,), N m."""
    A = a.packed()
    v = np.asarray(qd, dtype=float)
    return np.array([_friction_sign(float(v[i]), float(np.sign(v[i])), i, A) for i in range(2)])


def rhs(t: float, x: np.ndarray, u: np.ndarray, a: ArmParams) -> np.ndarray:
    """``x' = f(t, x, u, params)`` with ``x = [q1, q2, q1', q2']``, ``u = [tau1, tau2, d1, d2]``."""
    out = np.empty(4)
    _arm_rhs(np.ascontiguousarray(x, dtype=float), np.ascontiguousarray(u, dtype=float), a.packed(), out)
    return out


def energy(x: np.ndarray, a: ArmParams) -> float:
    """Kinetic plus potential energy, J."""
    return float(_arm_energy(np.ascontiguousarray(x, dtype=float), a.packed()))


# --------------------------------------------------------------------------------------
# Friction switches: integration segment by segment between the switches
# --------------------------------------------------------------------------------------
#
# ``sgn(q')`` makes the right-hand side discontinuous where a joint reverses, and RK4 across
# the jump is only first-order accurate (measured open loop, 1 ms steps: 2e-4 rad with 4
# substeps, 7e-6 with 16). Between switches the dynamics are smooth if the sign of each
# joint's friction is frozen, so each RK4 substep is taken in a *mode*: a frozen sign
# ``s_i`` for every moving joint and ``stuck_i`` for a joint held by static friction.
# Events end a mode inside a substep: a moving joint's velocity reaching zero
# (``s_i q_i'`` crossing 0) or a stuck joint's required friction exceeding the static
# level (``Fs_i - |F_i|`` crossing 0). The event is located by bisection on the fraction
# of the substep (to 1e-13 of it), the substep is split there, the mode is re-decided
# (a joint at rest stays stuck while the friction that keeps it there is within
# ``+-Fs_i``, else it moves in the direction of that force) and the rest of the substep
# is integrated in the new mode.

_BISECTIONS = 45
_MAX_EVENTS = 16
_HOLD = 1.0 - 1e-9  # a joint at rest stays stuck while |friction needed| <= _HOLD Fs (breakaway not re-held)



@kernel
def _mass(q1: float, q2: float, A: np.ndarray) -> np.ndarray:
    """``M(q)`` (2, 2)."""
    p1, p2, p3 = A[0], A[1], A[2]
    c2 = math.cos(q2)
    m12 = p2 + p3 * c2
    M = np.empty((2, 2))
    M[0, 0] = p1 + p2 + 2.0 * p3 * c2
    M[0, 1] = m12
    M[1, 0] = m12
    M[1, 1] = p2
    return M


@kernel
def _coriolis(q2: float, qd1: float, qd2: float, A: np.ndarray) -> np.ndarray:
    """``C(q, q')`` (2, 2)."""
    h = A[2] * math.sin(q2)
    C = np.empty((2, 2))
    C[0, 0] = h * -qd2
    C[0, 1] = h * -(qd1 + qd2)
    C[1, 0] = h * qd1
    C[1, 1] = h * 0.0
    return C


@kernel
def _gravity(q1: float, q2: float, A: np.ndarray) -> tuple[float, float]:
    """``g(q)``, N m."""
    c12 = math.cos(q1 + q2)
    return A[3] * A[5] * math.cos(q1) + A[4] * A[5] * c12, A[4] * A[5] * c12


@kernel
def _friction_sign(qd: float, sgn: float, i: int, A: np.ndarray) -> float:
    """Friction of joint ``i`` with the sign ``sgn``: ``Fv q' + (Fc + (Fs - Fc) exp(-(q'/vs)^2)) sgn``."""
    Fv, Fc, Fs, vs = A[6 + i], A[8 + i], A[10 + i], A[12]
    strib = Fc + (Fs - Fc) * math.exp(-((qd / vs) ** 2)) if vs > 0 else Fc
    return Fv * qd + strib * sgn


@kernel
def _base_force(x: np.ndarray, u: np.ndarray, A: np.ndarray) -> tuple[float, float]:
    """``tau + d - C(q, q') q' - g(q)``: every generalized force except friction."""
    h = A[2] * math.sin(x[1])
    qd1, qd2 = x[2], x[3]
    g0, g1 = _gravity(x[0], x[1], A)
    b0 = u[0] + u[2] - ((h * -qd2) * qd1 + (h * -(qd1 + qd2)) * qd2) - g0
    b1 = u[1] + u[3] - ((h * qd1) * qd1 + (h * 0.0) * qd2) - g1
    return b0, b1


@kernel
def _accel(x: np.ndarray, u: np.ndarray, A: np.ndarray, s: np.ndarray,
           stuck: np.ndarray) -> tuple[float, float, float, float]:
    """Accelerations ``(q1'', q2'')`` in the mode ``(s, stuck)`` and the friction ``(F1, F2)`` of
    the stuck joints (0 for moving ones): ``M q'' = b - F`` with ``q_i'' = 0`` and ``F_i``
    unknown where stuck."""
    p1, p2, p3 = A[0], A[1], A[2]
    c2 = math.cos(x[1])
    m12 = p2 + p3 * c2
    m11 = p1 + p2 + 2.0 * p3 * c2
    b0, b1 = _base_force(x, u, A)
    F0 = 0.0 if stuck[0] else _friction_sign(x[2], s[0], 0, A)
    F1 = 0.0 if stuck[1] else _friction_sign(x[3], s[1], 1, A)
    if not stuck[0] and not stuck[1]:
        a0, a1 = solve2(m11, m12, m12, p2, b0 - F0, b1 - F1)
        return a0, a1, 0.0, 0.0
    if stuck[0] and stuck[1]:
        return 0.0, 0.0, b0, b1
    if stuck[0]:  # joint 1 held, joint 2 moves
        a1 = (b1 - F1) / p2
        return 0.0, a1, b0 - m12 * a1, 0.0
    a0 = (b0 - F0) / m11
    return a0, 0.0, 0.0, b1 - m12 * a0


@kernel
def _mode_f(x: np.ndarray, u: np.ndarray, A: np.ndarray, s: np.ndarray, stuck: np.ndarray,
            out: np.ndarray) -> None:
    """Right-hand side (4,) in the mode ``(s, stuck)``: ``[q' (0 where stuck), q'']``."""
    a0, a1, _, _ = _accel(x, u, A, s, stuck)
    out[0] = 0.0 if stuck[0] else x[2]
    out[1] = 0.0 if stuck[1] else x[3]
    out[2] = a0
    out[3] = a1


@kernel
def _rk4_mode(x: np.ndarray, u: np.ndarray, A: np.ndarray, s: np.ndarray, stuck: np.ndarray,
              h: float) -> np.ndarray:
    """One RK4 step of length ``h`` in the mode ``(s, stuck)``, new state (4,)."""
    k1, k2, k3, k4, xs = np.empty(4), np.empty(4), np.empty(4), np.empty(4), np.empty(4)
    _mode_f(x, u, A, s, stuck, k1)
    rk4_stage(x, k1, 0.5 * h, xs)
    _mode_f(xs, u, A, s, stuck, k2)
    rk4_stage(x, k2, 0.5 * h, xs)
    _mode_f(xs, u, A, s, stuck, k3)
    rk4_stage(x, k3, h, xs)
    _mode_f(xs, u, A, s, stuck, k4)
    out = np.empty(4)
    rk4_update(x, k1, k2, k3, k4, h, out)
    return out


@kernel
def _event_hit(x: np.ndarray, u: np.ndarray, A: np.ndarray, s: np.ndarray, stuck: np.ndarray) -> bool:
    """True where an event function is negative: ``s_i q_i'`` (moving) or ``Fs_i - |F_i|`` (stuck)."""
    if not stuck[0] and not stuck[1]:
        return s[0] * x[2] < 0 or s[1] * x[3] < 0
    _, _, F0, F1 = _accel(x, u, A, s, stuck)
    g0 = A[10] - abs(F0) if stuck[0] else s[0] * x[2]
    g1 = A[11] - abs(F1) if stuck[1] else s[1] * x[3]
    return g0 < 0 or g1 < 0


@kernel
def _mode(x: np.ndarray, u: np.ndarray, A: np.ndarray, s: np.ndarray, stuck: np.ndarray) -> None:
    """Mode at ``x`` into ``s`` (2,) and ``stuck`` (2,): moving joints keep ``sign(q_i')``; for
    the joints at exactly zero speed the first consistent assignment of {stuck, +1, -1} is
    taken, in that order: stuck needs the holding friction within ``+-Fs_i``, moving with
    sign ``s_i`` needs ``s_i q_i'' > 0`` (the joint leaves zero speed in the direction its
    friction opposes); with none consistent (not met in practice), the first candidate."""
    zero = np.zeros(2, dtype=np.bool_)
    n_zero = 0
    for i in range(2):
        qd = x[2 + i]
        s[i] = 1.0 if qd > 0 else (-1.0 if qd < 0 else (0.0 if qd == 0 else qd))
        stuck[i] = False
        if qd == 0.0:
            zero[i] = True
            n_zero += 1
    if n_zero == 0:
        return
    options = np.array([0.0, 1.0, -1.0])  # 0: stuck
    s0 = s.copy()
    qdd = np.empty(2)
    Freq = np.empty(2)
    first_s = np.empty(2)
    first_stuck = np.zeros(2, dtype=np.bool_)
    have_first = False
    n1 = 3 if n_zero == 2 else 1
    for a0 in range(3):
        for a1 in range(n1):
            # the zero joints in order take options[a0] (and options[a1])
            for i in range(2):
                s[i] = s0[i]
                stuck[i] = False
            k = 0
            for i in range(2):
                if zero[i]:
                    c = options[a0] if k == 0 else options[a1]
                    stuck[i] = c == 0.0
                    s[i] = c
                    k += 1
            qdd[0], qdd[1], Freq[0], Freq[1] = _accel(x, u, A, s, stuck)
            ok = True
            for i in range(2):
                if zero[i]:
                    if stuck[i]:
                        if not abs(Freq[i]) <= _HOLD * A[10 + i]:
                            ok = False
                    elif not s[i] * qdd[i] >= -1e-9:
                        ok = False
            if ok:
                return
            if not have_first:
                have_first = True
                first_s[:] = s
                first_stuck[:] = stuck
    s[:] = first_s
    stuck[:] = first_stuck


@kernel
def arm_integrate(x: np.ndarray, u: np.ndarray, h: float, n_sub: int, A: np.ndarray, events: bool) -> np.ndarray:
    """State after ``h`` with ``n_sub`` RK4 substeps, inputs held.

    With ``events`` each substep is split at the friction switches (see the comment above
    :func:`integrate_switching`); without, plain RK4 across them (first-order there).

    Parameters
    ----------
    x : ndarray, shape (4,)
        ``[q1, q2, q1', q2']`` (not modified).
    u : ndarray, shape (4,)
        ``[tau1, tau2, d1, d2]``.
    h : float
        Step, s.
    n_sub : int
        Substeps.
    A : ndarray, shape (13,)
        Packed parameters (:meth:`ArmParams.packed`).
    events : bool
        Split the substeps at the friction switches.

    Returns
    -------
    ndarray, shape (4,)
    """
    xc = x.copy()
    hs = h / n_sub
    s = np.empty(2)
    stuck = np.zeros(2, dtype=np.bool_)
    if not events:
        k1, k2, k3, k4, xs = np.empty(4), np.empty(4), np.empty(4), np.empty(4), np.empty(4)
        for _ in range(n_sub):
            _arm_rhs(xc, u, A, k1)
            rk4_stage(xc, k1, 0.5 * hs, xs)
            _arm_rhs(xs, u, A, k2)
            rk4_stage(xc, k2, 0.5 * hs, xs)
            _arm_rhs(xs, u, A, k3)
            rk4_stage(xc, k3, hs, xs)
            _arm_rhs(xs, u, A, k4)
            rk4_update(xc, k1, k2, k3, k4, hs, xc)
        return xc
    for _ in range(n_sub):
        left = hs
        for _ in range(_MAX_EVENTS):
            _mode(xc, u, A, s, stuck)
            x1 = _rk4_mode(xc, u, A, s, stuck, left)
            if not _event_hit(x1, u, A, s, stuck):
                xc = x1
                left = 0.0
                break
            lo, hi = 0.0, 1.0  # event between the fractions lo (before) and hi (after)
            for _ in range(_BISECTIONS):
                mid = 0.5 * (lo + hi)
                if _event_hit(_rk4_mode(xc, u, A, s, stuck, mid * left), u, A, s, stuck):
                    hi = mid
                else:
                    lo = mid
            xe = _rk4_mode(xc, u, A, s, stuck, hi * left)
            # a moving joint whose speed crossed zero is put at exactly zero (the mode test
            # then decides whether it sticks or reverses)
            for i in range(2):
                if not stuck[i] and s[i] * xe[2 + i] <= 0.0:
                    xe[2 + i] = 0.0
            xc = xe
            left = (1.0 - hi) * left
        if left > 0.0:  # too many events in one substep: finish it in the last mode
            _mode(xc, u, A, s, stuck)
            xc = _rk4_mode(xc, u, A, s, stuck, left)
    return xc


@kernel
def _arm_rhs(x: np.ndarray, u: np.ndarray, A: np.ndarray, out: np.ndarray) -> None:
    """``x'`` (4,) with the friction's sign taken from ``sign(q')`` (the smooth-free form)."""
    M = _mass(x[0], x[1], A)
    b0, b1 = _base_force(x, u, A)
    r = np.empty(2)
    for i in range(2):
        qd = x[2 + i]
        sg = 1.0 if qd > 0 else (-1.0 if qd < 0 else 0.0 * qd)
        r[i] = (b0 if i == 0 else b1) - _friction_sign(qd, sg, i, A)
    sol = solve(M, r)
    out[0] = x[2]
    out[1] = x[3]
    out[2] = sol[0]
    out[3] = sol[1]


@kernel
def _arm_energy(x: np.ndarray, A: np.ndarray) -> float:
    M = _mass(x[0], x[1], A)
    pot = A[5] * (A[3] * math.sin(x[0]) + A[4] * math.sin(x[0] + x[1]))
    v0 = 0.5 * x[2] * M[0, 0] + 0.5 * x[3] * M[1, 0]
    v1 = 0.5 * x[2] * M[0, 1] + 0.5 * x[3] * M[1, 1]
    return v0 * x[2] + v1 * x[3] + pot


@kernel
def arm_outputs(x: np.ndarray, noise: np.ndarray, A: np.ndarray, q: np.ndarray, q_dot: np.ndarray,
                q_true: np.ndarray, q_dot_true: np.ndarray, friction_torque: np.ndarray) -> float:
    """The arm's outputs from the state ``x`` (4,) and the measurement noise (4,); returns the energy.

    ``q = x[:2] + noise[:2]``, ``q_dot = x[2:] + noise[2:]``, the true values, and the
    friction torque ``F(q')`` (with ``sgn(q')``), each (2,), written in place.
    """
    for i in range(2):
        q_true[i] = x[i]
        q_dot_true[i] = x[2 + i]
        q[i] = x[i] + noise[i]
        q_dot[i] = x[2 + i] + noise[2 + i]
        qd = x[2 + i]
        sg = 1.0 if qd > 0 else (-1.0 if qd < 0 else 0.0 * qd)
        friction_torque[i] = _friction_sign(qd, sg, i, A)
    return _arm_energy(x, A)


def integrate_switching(x: np.ndarray, u: np.ndarray, h: float, n_sub: int, a: ArmParams) -> np.ndarray:
    """State after ``h`` with ``n_sub`` RK4 substeps, each split at the friction switches.

    The kernel :func:`arm_integrate` with ``events = True``.

    Parameters
    ----------
    x : ndarray, shape (4,)
        ``[q1, q2, q1', q2']``.
    u : ndarray, shape (4,)
        ``[tau1, tau2, d1, d2]``, held over the step.
    h : float
        Step, s.
    n_sub : int
        Substeps (the smooth parts are fourth-order accurate in ``h / n_sub``).
    a : ArmParams

    Returns
    -------
    ndarray, shape (4,)
    """
    return arm_integrate(np.ascontiguousarray(x, dtype=float), np.ascontiguousarray(u, dtype=float),
                         float(h), int(n_sub), a.packed(), True)
