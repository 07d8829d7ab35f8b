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

__all__ = ["ArmParams", "mass_matrix", "coriolis", "gravity", "friction", "rhs", "energy"]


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
