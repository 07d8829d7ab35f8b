"""Two 3-link planar robots holding one object: seed 000 §4 (seed-models §1.1, §1.4).

Generalised coordinates ``q = [q1; q2]``: object pose ``q1 = [x, y, phi]`` and joint
angles ``q2 = [th11, th12, th13, th21, th22, th23]``; six holonomic constraints (closed
chains) leave three degrees of freedom. Bases at (0, 0) and (2, 0), link lengths 1 m,
object length 1 m, gravity along -y.

Constraints (seed 000, "2" restored): ``[x - 0.5 cos phi, y - 0.5 sin phi, phi] = psi1``
and ``[x + 0.5 cos phi - 2, y + 0.5 sin phi, phi + pi] = psi2`` with
``psi_j = [cos th_j1 + cos th_j12, sin th_j1 + sin th_j12, th_j1 + th_j2 + th_j3]``.

Dynamics (21): ``M q'' + C q' + g + tau_d = [0_3; tau] + A^T lambda`` with
``A = [A1, A2]`` the constraint Jacobian. Simulated in reduced form on ``(q1, q1')``:
``q2`` from closed-form inverse kinematics (fixed elbow branch), ``q2' = -A2^-1 A1 q1'``,
``(J^T M J) q1'' = J^T([0; tau] - M Jdot q1' - C J q1' - g - tau_d)``, ``J = [I3; -A2^-1 A1]``;
the constraint force follows exactly as ``lambda = A2^-T([M q'' + C q' + g + tau_d]_{4..9} - tau)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "CoopParams", "KinematicsError", "inverse_kinematics", "A1", "A2", "jacobian", "mass_matrix",
    "coriolis", "gravity", "state_of", "accelerations", "rhs", "energy", "internal_force", "constraint_force",
    "constraint_residual", "dae_accelerations", "SingularConfigurationError", "arm_conditioning",
    "check_conditioning",
]


class KinematicsError(ValueError):
    """The object pose is out of reach of an arm (no inverse kinematics)."""


class SingularConfigurationError(KinematicsError):
    """An arm is close to a singular configuration (folded, theta_j2 -> pi, or stretched,
    theta_j2 -> 0): the constraint Jacobian ``A2`` of that arm loses rank, ``J`` and the
    reduced inertia ``J^T M J`` blow up, and the fixed elbow branch of the inverse
    kinematics cannot follow the motion through it."""


def arm_conditioning(th: np.ndarray) -> np.ndarray:
    """Smallest singular value of each arm's block of ``A2`` (2,) (1 for a unit
    two-link arm in a right-angle elbow; 0 when folded or stretched). For this arm
    ``sigma_min`` falls as ``|sin theta_j2| / 2`` near the singular elbow angles."""
    return np.array([float(np.linalg.svd(_A2j(th[3 * j:3 * j + 3]), compute_uv=False).min()) for j in range(2)])


def check_conditioning(th: np.ndarray, min_sigma: float) -> None:
    """Raise :class:`SingularConfigurationError` if an arm's ``sigma_min(A2_j) < min_sigma``."""
    sv = arm_conditioning(th)
    for j in range(2):
        if sv[j] < min_sigma:
            t2 = float(th[3 * j + 1])
            kind = "folded" if np.cos(t2) < 0 else "stretched"
            raise SingularConfigurationError(
                f"singular configuration: arm {j + 1} is nearly {kind} (theta_{j + 1}2 = {t2:.4g} rad, "
                f"smallest singular value of its constraint Jacobian A2 = {sv[j]:.3g} < min_sigma = "
                f"{min_sigma:g})"
            )


@dataclass(frozen=True)
class CoopParams:
    """Parameters (seed 000 §4; a_j = (5, 3, 3.05, 0.05), mo = 1, Io = 0.25)."""

    mo: float = 1.0
    Io: float = 0.25
    a1: np.ndarray = field(default_factory=lambda: np.array([5.0, 3.0, 3.05, 0.05]))
    a2: np.ndarray = field(default_factory=lambda: np.array([5.0, 3.0, 3.05, 0.05]))
    g: float = 9.8
    base2: float = 2.0
    half: float = 0.5


def _grip_points(q1: np.ndarray, p: CoopParams) -> tuple[np.ndarray, np.ndarray]:
    x, y, phi = q1
    c, s = np.cos(phi), np.sin(phi)
    return (np.array([x - p.half * c, y - p.half * s]),
            np.array([x + p.half * c - p.base2, y + p.half * s]))


def inverse_kinematics(q1: np.ndarray, p: CoopParams) -> np.ndarray:
    """Joint angles (6,) holding the object at ``q1``; fixed elbow branches (seed-models §1.4).

    Raises
    ------
    KinematicsError
        If a grip point is out of reach (``|p_j| >= 2`` or ``|p_j| == 0``).
    """
    th = np.zeros(6)
    for j, (pt, elbow, off) in enumerate(zip(_grip_points(q1, p), (-1.0, 1.0), (0.0, np.pi), strict=True)):
        r2 = float(pt @ pt)
        if not (1e-12 < r2 < 4.0 - 1e-9):
            raise KinematicsError(
                f"arm {j + 1} cannot reach its grip point ({pt[0]:.4g}, {pt[1]:.4g}) m: distance "
                f"{np.sqrt(r2):.4g} m is outside (0, 2) m"
            )
        c2 = (r2 - 2.0) / 2.0
        s2 = elbow * np.sqrt(max(0.0, 1.0 - c2 * c2))
        t2 = np.arctan2(s2, c2)
        t1 = np.arctan2(pt[1], pt[0]) - np.arctan2(s2, 1.0 + c2)
        t3 = q1[2] + off - t1 - t2
        th[3 * j:3 * j + 3] = (t1, t2, t3)
    return th


def A1(phi: float, p: CoopParams) -> np.ndarray:
    """``A1 = d phi / d q1`` (6, 3)."""
    c, s = np.cos(phi), np.sin(phi)
    h = p.half
    return np.array([[1, 0, h * s], [0, 1, -h * c], [0, 0, 1],
                     [1, 0, -h * s], [0, 1, h * c], [0, 0, 1]], dtype=float)


def _A2j(t: np.ndarray) -> np.ndarray:
    s1, c1 = np.sin(t[0]), np.cos(t[0])
    s12, c12 = np.sin(t[0] + t[1]), np.cos(t[0] + t[1])
    return -np.array([[-s1 - s12, -s12, 0.0], [c1 + c12, c12, 0.0], [1.0, 1.0, 1.0]])


def A2(th: np.ndarray) -> np.ndarray:
    """``A2 = d phi / d q2`` (6, 6), block diagonal."""
    out = np.zeros((6, 6))
    out[:3, :3] = _A2j(th[:3])
    out[3:, 3:] = _A2j(th[3:])
    return out


def jacobian(q1: np.ndarray, th: np.ndarray, p: CoopParams) -> np.ndarray:
    """``J = [I3; -A2^-1 A1]`` (9, 3): ``q' = J q1'``."""
    return np.vstack([np.eye(3), -np.linalg.solve(A2(th), A1(q1[2], p))])


def _Mj(t: np.ndarray, a: np.ndarray) -> np.ndarray:
    c2 = np.cos(t[1])
    m11 = a[0] + 2 * a[1] * c2 + a[2]
    m12 = a[1] * c2 + a[2]
    return np.array([[m11, m12, a[3]], [m12, a[2], a[3]], [a[3], a[3], a[3]]])


def mass_matrix(th: np.ndarray, p: CoopParams) -> np.ndarray:
    """``M = blkdiag(diag(mo, mo, Io), M1, M2)`` (9, 9)."""
    M = np.zeros((9, 9))
    M[0, 0] = M[1, 1] = p.mo
    M[2, 2] = p.Io
    M[3:6, 3:6] = _Mj(th[:3], p.a1)
    M[6:9, 6:9] = _Mj(th[3:], p.a2)
    return M


def _Cj(t: np.ndarray, td: np.ndarray, a: np.ndarray) -> np.ndarray:
    h = a[1] * np.sin(t[1])
    return np.array([[-h * td[1], -h * (td[0] + td[1]), 0.0], [h * td[0], 0.0, 0.0], [0.0, 0.0, 0.0]])


def coriolis(th: np.ndarray, thd: np.ndarray, p: CoopParams) -> np.ndarray:
    """``C(q, q')`` (9, 9); ``C0 = 0``."""
    C = np.zeros((9, 9))
    C[3:6, 3:6] = _Cj(th[:3], thd[:3], p.a1)
    C[6:9, 6:9] = _Cj(th[3:], thd[3:], p.a2)
    return C


def gravity(th: np.ndarray, p: CoopParams) -> np.ndarray:
    """``g(q)`` (9,): ``g0 = [0, mo g, 0]``, ``gj = [(a1 c1 + a2 c12) g, a2 c12 g, 0]`` (l1 = 1 m)."""
    out = np.zeros(9)
    out[1] = p.mo * p.g
    for j, a in ((0, p.a1), (1, p.a2)):
        t = th[3 * j:3 * j + 3]
        c1, c12 = np.cos(t[0]), np.cos(t[0] + t[1])
        out[3 + 3 * j:6 + 3 * j] = [(a[0] * c1 + a[1] * c12) * p.g, a[1] * c12 * p.g, 0.0]
    return out


@dataclass
class Configuration:
    """Everything at one state: joint angles, velocities, J, J' q1', M, C, g."""

    th: np.ndarray
    thd: np.ndarray
    J: np.ndarray
    Jdot_q1d: np.ndarray
    M: np.ndarray
    C: np.ndarray
    gv: np.ndarray
    A1: np.ndarray
    A2: np.ndarray


def state_of(q1: np.ndarray, q1d: np.ndarray, p: CoopParams) -> Configuration:
    """Joint angles and velocities and the matrices of the reduced model at ``(q1, q1')``."""
    th = inverse_kinematics(q1, p)
    a1, a2 = A1(q1[2], p), A2(th)
    J = np.vstack([np.eye(3), -np.linalg.solve(a2, a1)])
    thd = J[3:] @ q1d
    # Jdot q1' = [0; -A2^-1 (A1dot q1' + A2dot q2')]
    phid = q1d[2]
    a1dq = p.half * phid * phid * np.array([np.cos(q1[2]), np.sin(q1[2]), 0.0,
                                            -np.cos(q1[2]), -np.sin(q1[2]), 0.0])
    a2dq = np.zeros(6)
    for j in range(2):
        t, td = th[3 * j:3 * j + 3], thd[3 * j:3 * j + 3]
        w1, w12 = td[0], td[0] + td[1]
        a2dq[3 * j:3 * j + 3] = [np.cos(t[0]) * w1 ** 2 + np.cos(t[0] + t[1]) * w12 ** 2,
                                 np.sin(t[0]) * w1 ** 2 + np.sin(t[0] + t[1]) * w12 ** 2, 0.0]
    jdq = np.concatenate([np.zeros(3), -np.linalg.solve(a2, a1dq + a2dq)])
    return Configuration(th, thd, J, jdq, mass_matrix(th, p), coriolis(th, thd, p), gravity(th, p), a1, a2)


def accelerations(cfg: Configuration, q1d: np.ndarray, tau: np.ndarray, tau_d: np.ndarray) -> np.ndarray:
    """Reduced dynamics: ``q1''`` (3,)."""
    J, M = cfg.J, cfg.M
    qdot = J @ q1d
    u = np.concatenate([np.zeros(3), tau]) - M @ cfg.Jdot_q1d - cfg.C @ qdot - cfg.gv - tau_d
    return np.linalg.solve(J.T @ M @ J, J.T @ u)


def rhs(t: float, x: np.ndarray, u: np.ndarray, p: CoopParams) -> np.ndarray:
    """``x' = f(t, x, u, params)``, ``x = [q1, q1']`` (6,), ``u = [tau (6), tau_d (9)]``."""
    q1, q1d = x[:3], x[3:]
    cfg = state_of(q1, q1d, p)
    return np.concatenate([q1d, accelerations(cfg, q1d, u[:6], u[6:])])


def constraint_force(cfg: Configuration, q1d: np.ndarray, q1dd: np.ndarray, tau: np.ndarray,
                     tau_d: np.ndarray) -> np.ndarray:
    """``lambda = A2^-T([M q'' + C q' + g + tau_d]_{4..9} - tau)`` (6,)."""
    qdd = cfg.J @ q1dd + cfg.Jdot_q1d
    gen = cfg.M @ qdd + cfg.C @ (cfg.J @ q1d) + cfg.gv + tau_d
    return np.linalg.solve(cfg.A2.T, gen[3:] - tau)


def internal_force(lam: np.ndarray, a1: np.ndarray) -> np.ndarray:
    """Internal part ``(I - A1 (A1^T A1)^-1 A1^T) lambda`` (6,): squeezes the object, moves nothing."""
    return lam - a1 @ np.linalg.solve(a1.T @ a1, a1.T @ lam)


def constraint_residual(q1: np.ndarray, th: np.ndarray, p: CoopParams) -> float:
    """Largest absolute constraint violation ``|phi(q)|``."""
    x, y, phi = q1
    c, s = np.cos(phi), np.sin(phi)
    res = []
    for j, (pt_x, pt_y, ang) in enumerate(((x - p.half * c, y - p.half * s, phi),
                                           (x + p.half * c - p.base2, y + p.half * s, phi + np.pi))):
        t = th[3 * j:3 * j + 3]
        psi = (np.cos(t[0]) + np.cos(t[0] + t[1]), np.sin(t[0]) + np.sin(t[0] + t[1]), t.sum())
        d_ang = (ang - psi[2] + np.pi) % (2 * np.pi) - np.pi
        res += [pt_x - psi[0], pt_y - psi[1], d_ang]
    return float(np.max(np.abs(res)))


def energy(x: np.ndarray, p: CoopParams) -> float:
    """Kinetic plus potential energy of the closed chain, J."""
    cfg = state_of(x[:3], x[3:], p)
    qdot = cfg.J @ x[3:]
    pot = p.mo * p.g * x[1]
    for j, a in ((0, p.a1), (1, p.a2)):
        t = cfg.th[3 * j:3 * j + 3]
        pot += p.g * (a[0] * np.sin(t[0]) + a[1] * np.sin(t[0] + t[1]))
    return float(0.5 * qdot @ cfg.M @ qdot + pot)


def dae_accelerations(q1: np.ndarray, q1d: np.ndarray, tau: np.ndarray, p: CoopParams,
                      tau_d: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Index-1 solve of the full 9-coordinate model (the cross-check).

    ``[[M, -A^T], [A, 0]] [q''; lambda] = [u - C q' - g - tau_d; -A' q']`` with
    ``A = [A1, A2]``, ``A' q'`` by central differences of ``A`` along ``q'``.

    Returns
    -------
    qdd : ndarray, shape (9,)
    lam : ndarray, shape (6,)
    """
    tau_d = np.zeros(9) if tau_d is None else tau_d
    th = inverse_kinematics(q1, p)
    a = np.hstack([A1(q1[2], p), A2(th)])
    qd = np.concatenate([q1d, -np.linalg.solve(A2(th), A1(q1[2], p) @ q1d)])
    h = 1e-6
    q = np.concatenate([q1, th])

    def amat(qq: np.ndarray) -> np.ndarray:
        return np.hstack([A1(qq[2], p), A2(qq[3:])])

    adot_qd = (amat(q + h * qd) - amat(q - h * qd)) / (2 * h) @ qd
    M, C, gv = mass_matrix(th, p), coriolis(th, qd[3:], p), gravity(th, p)
    u = np.concatenate([np.zeros(3), tau])
    kkt = np.block([[M, -a.T], [a, np.zeros((6, 6))]])
    sol = np.linalg.solve(kkt, np.concatenate([u - C @ qd - gv - tau_d, -adot_qd]))
    return sol[:9], sol[9:]
