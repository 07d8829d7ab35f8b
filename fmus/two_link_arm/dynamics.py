"""Two-link planar arm with joint friction (seed 001 Example 2; seed-models §2.4).

``M(q) q'' + C(q, q') q' + g(q) + F(q') = tau + d`` with::

    M = [[p1 + p2 + 2 p3 cos q2, p2 + p3 cos q2], [p2 + p3 cos q2, p2]]
    C = p3 sin q2 [[-q2', -(q1' + q2')], [q1', 0]]
    g = [p4 g cos q1 + p5 g cos(q1 + q2), p5 g cos(q1 + q2)]
    F = Fv q' + (Fc + (Fs - Fc) exp(-(q'/vs)^2)) sgn(q')     (viscous, Coulomb, Stribeck)

``M' - 2C`` is skew-symmetric; the total energy ``1/2 q'^T M q' + P(q)`` with
``P = p4 g sin q1 + p5 g sin(q1 + q2)`` is conserved when friction, torque and
disturbance vanish. In seed 001's form ``q'' = f(q, q') + G(q) u + w`` with ``G = M^-1``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["ArmParams", "mass_matrix", "coriolis", "gravity", "friction", "rhs", "energy",
           "integrate_switching"]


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


def mass_matrix(q: np.ndarray, a: ArmParams) -> np.ndarray:
    """Inertia matrix ``M(q)``, shape (2, 2), symmetric positive definite."""
    p1, p2, p3 = a.p[0], a.p[1], a.p[2]
    c2 = np.cos(q[1])
    m12 = p2 + p3 * c2
    return np.array([[p1 + p2 + 2.0 * p3 * c2, m12], [m12, p2]])


def coriolis(q: np.ndarray, qd: np.ndarray, a: ArmParams) -> np.ndarray:
    """Coriolis/centrifugal matrix ``C(q, q')``, shape (2, 2)."""
    h = a.p[2] * np.sin(q[1])
    return h * np.array([[-qd[1], -(qd[0] + qd[1])], [qd[0], 0.0]])


def gravity(q: np.ndarray, a: ArmParams) -> np.ndarray:
    """Gravity torques ``g(q)``, shape (2,), N m."""
    c12 = np.cos(q[0] + q[1])
    return np.array([a.p[3] * a.g * np.cos(q[0]) + a.p[4] * a.g * c12, a.p[4] * a.g * c12])


def friction(qd: np.ndarray, a: ArmParams) -> np.ndarray:
    """Joint friction ``F(q')``: viscous + Coulomb + Stribeck, shape (2,), N m."""
    strib = a.Fc + (a.Fs - a.Fc) * np.exp(-((qd / a.vs) ** 2)) if a.vs > 0 else a.Fc
    return a.Fv * qd + strib * np.sign(qd)


def rhs(t: float, x: np.ndarray, u: np.ndarray, a: ArmParams) -> np.ndarray:
    """``x' = f(t, x, u, params)`` with ``x = [q1, q2, q1', q2']``, ``u = [tau1, tau2, d1, d2]``."""
    q, qd = x[:2], x[2:]
    M = mass_matrix(q, a)
    rhs_ = u[:2] + u[2:] - coriolis(q, qd, a) @ qd - gravity(q, a) - friction(qd, a)
    return np.concatenate([qd, np.linalg.solve(M, rhs_)])


def energy(x: np.ndarray, a: ArmParams) -> float:
    """Kinetic plus potential energy, J."""
    q, qd = x[:2], x[2:]
    pot = a.g * (a.p[3] * np.sin(q[0]) + a.p[4] * np.sin(q[0] + q[1]))
    return float(0.5 * qd @ mass_matrix(q, a) @ qd + pot)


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


def _base_force(q: np.ndarray, qd: np.ndarray, u: np.ndarray, a: ArmParams) -> np.ndarray:
    """``tau + d - C(q, q') q' - g(q)``: every generalized force except friction."""
    return u[:2] + u[2:] - coriolis(q, qd, a) @ qd - gravity(q, a)


def _moving_friction(qd: np.ndarray, s: np.ndarray, a: ArmParams) -> np.ndarray:
    """Friction with the sign frozen to ``s`` (smooth in ``q'``)."""
    strib = a.Fc + (a.Fs - a.Fc) * np.exp(-((qd / a.vs) ** 2)) if a.vs > 0 else a.Fc
    return a.Fv * qd + strib * s


def _accel(x: np.ndarray, u: np.ndarray, a: ArmParams, s: np.ndarray,
           stuck: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Accelerations in the mode ``(s, stuck)`` and the friction of the stuck joints (0 for
    moving ones): ``M q'' = b - F`` with ``q_i'' = 0`` and ``F_i`` unknown where stuck."""
    q, qd = x[:2], x[2:]
    M = mass_matrix(q, a)
    b = _base_force(q, qd, u, a)
    F = np.where(stuck, 0.0, _moving_friction(qd, s, a))
    if not stuck.any():
        return np.linalg.solve(M, b - F), np.zeros(2)
    if stuck.all():
        return np.zeros(2), b.copy()
    i = int(np.argmax(stuck))  # the stuck joint
    j = 1 - i
    qdd = np.zeros(2)
    qdd[j] = (b[j] - F[j]) / M[j, j]
    Freq = np.zeros(2)
    Freq[i] = b[i] - M[i, j] * qdd[j]
    return qdd, Freq


def _mode(x: np.ndarray, u: np.ndarray, a: ArmParams) -> tuple[np.ndarray, np.ndarray]:
    """Mode at ``x``: moving joints keep ``sign(q_i')``; for the joints at exactly zero speed
    the first consistent assignment of {stuck, +1, -1} is taken, in that order: stuck needs
    the holding friction within ``+-Fs_i``, moving with sign ``s_i`` needs ``s_i q_i'' > 0``
    (the joint leaves zero speed in the direction its friction opposes)."""
    qd = x[2:]
    s0 = np.sign(qd)
    zero = [i for i in range(2) if qd[i] == 0.0]
    if not zero:
        return s0, np.zeros(2, dtype=bool)
    options = (0.0, 1.0, -1.0)  # 0: stuck
    best = None
    for c0 in options:
        for c1 in options if len(zero) == 2 else (None,):
            choice = dict(zip(zero, (c0,) if c1 is None else (c0, c1), strict=True))
            s = s0.copy()
            stuck = np.zeros(2, dtype=bool)
            for i, c in choice.items():
                stuck[i] = c == 0.0
                s[i] = c
            qdd, Freq = _accel(x, u, a, s, stuck)
            ok = all((abs(Freq[i]) <= _HOLD * a.Fs[i]) if c == 0.0 else (c * qdd[i] >= -1e-9)
                     for i, c in choice.items())
            if ok:
                return s, stuck
            if best is None:
                best = (s, stuck)
    return best  # no consistent mode (not met in practice): the first candidate


def _rk4_mode(x: np.ndarray, u: np.ndarray, a: ArmParams, s: np.ndarray, stuck: np.ndarray,
              h: float) -> np.ndarray:
    if not stuck.any():
        def f(y: np.ndarray) -> np.ndarray:
            q, qd = y[:2], y[2:]
            b = u[:2] + u[2:] - coriolis(q, qd, a) @ qd - gravity(q, a) - _moving_friction(qd, s, a)
            return np.concatenate([qd, np.linalg.solve(mass_matrix(q, a), b)])
    else:
        def f(y: np.ndarray) -> np.ndarray:
            qdd, _ = _accel(y, u, a, s, stuck)
            return np.concatenate([np.where(stuck, 0.0, y[2:]), qdd])

    k1 = f(x)
    k2 = f(x + 0.5 * h * k1)
    k3 = f(x + 0.5 * h * k2)
    k4 = f(x + h * k3)
    return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def _events(x: np.ndarray, u: np.ndarray, a: ArmParams, s: np.ndarray, stuck: np.ndarray) -> np.ndarray:
    """Event functions (2,): ``s_i q_i'`` for moving joints, ``Fs_i - |F_i|`` for stuck
    ones; the mode ends where one of them becomes negative."""
    if not stuck.any():
        return s * x[2:]
    _, Freq = _accel(x, u, a, s, stuck)
    return np.where(stuck, a.Fs - np.abs(Freq), s * x[2:])


def integrate_switching(x: np.ndarray, u: np.ndarray, h: float, n_sub: int, a: ArmParams) -> np.ndarray:
    """State after ``h`` with ``n_sub`` RK4 substeps, each split at the friction switches.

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
    x = np.array(x, dtype=float)
    hs = h / n_sub
    for _ in range(n_sub):
        left = hs
        for _ in range(_MAX_EVENTS):
            s, stuck = _mode(x, u, a)
            x1 = _rk4_mode(x, u, a, s, stuck, left)
            g1 = _events(x1, u, a, s, stuck)
            if not (g1 < 0).any():
                x = x1
                left = 0.0
                break
            lo, hi = 0.0, 1.0  # event between the fractions lo (before) and hi (after)
            for _ in range(_BISECTIONS):
                mid = 0.5 * (lo + hi)
                if (_events(_rk4_mode(x, u, a, s, stuck, mid * left), u, a, s, stuck) < 0).any():
                    hi = mid
                else:
                    lo = mid
            xe = _rk4_mode(x, u, a, s, stuck, hi * left)
            # a moving joint whose speed crossed zero is put at exactly zero (the mode test
            # then decides whether it sticks or reverses)
            ge = s * xe[2:]
            xe[2:] = np.where(~stuck & (ge <= 0.0), 0.0, xe[2:])
            x = xe
            left = (1.0 - hi) * left
        if left > 0.0:  # too many events in one substep: finish it in the last mode
            s, stuck = _mode(x, u, a)
            x = _rk4_mode(x, u, a, s, stuck, left)
    return x
