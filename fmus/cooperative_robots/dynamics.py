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

The inverse kinematics, ``A1``, ``A2``, ``M``, ``C``, ``g``, the configuration of the
reduced model (:func:`configuration_into`), its accelerations (:func:`accelerations_into`),
the right-hand side (:func:`coop_rhs`), the arms' conditioning and the RK4 step with its
checks (:func:`coop_integrate`) are compiled kernels (:mod:`controllers.jit`) on the
packed parameters of :func:`packed`; the array-returning functions below call them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from fuzzycosim.controllers.jit import kernel
from fuzzycosim.controllers.linalg import normal_solve, solve
from fuzzycosim.fmus.common.integrate import rk4_stage, rk4_update

__all__ = [
    "CoopParams", "KinematicsError", "inverse_kinematics", "A1", "A2", "jacobian", "mass_matrix",
    "coriolis", "gravity", "state_of", "accelerations", "rhs", "energy", "internal_force", "constraint_force",
    "constraint_residual", "dae_accelerations", "SingularConfigurationError", "arm_conditioning",
    "check_conditioning", "packed", "ik_into", "configuration_into", "accelerations_into", "coop_rhs",
    "coop_integrate", "sigma_min_into", "constraint_force_into", "internal_force_into", "residual_of", "energy_of",
    "coop_outputs",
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
    ``sigma_min`` falls as ``|sin theta_j2| / 2`` near the singular elbow angles (:func:`sigma_min_into`)."""
    out = np.empty(2)
    sigma_min_into(np.ascontiguousarray(th, dtype=float), out)
    return out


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


def packed(p: CoopParams) -> np.ndarray:
    """The kernels' parameters (13,): ``[mo, Io, a_11..a_14, a_21..a_24, g, base2, half]``."""
    return np.concatenate([[p.mo, p.Io], np.asarray(p.a1, dtype=float), np.asarray(p.a2, dtype=float),
                           [p.g, p.base2, p.half]])


@kernel
def _grip_points_into(q1: np.ndarray, P: np.ndarray, out: np.ndarray) -> None:
    """Grip points of the arms (4,): ``[x - h cos phi, y - h sin phi, x + h cos phi - base2, y + h sin phi]``."""
    x, y, phi = q1[0], q1[1], q1[2]
    c, s = math.cos(phi), math.sin(phi)
    h = P[12]
    out[0] = x - h * c
    out[1] = y - h * s
    out[2] = x + h * c - P[11]
    out[3] = y + h * s


@kernel
def ik_into(q1: np.ndarray, P: np.ndarray, th: np.ndarray) -> int:
    """Joint angles (6,) into ``th`` holding the object at ``q1`` (3,); fixed elbow branches.

    Returns
    -------
    int
        0, or ``j`` (1 or 2) when arm ``j``'s grip point is out of reach (``|p_j|^2`` not
        in ``(1e-12, 4 - 1e-9)``).
    """
    pts = np.empty(4)
    _grip_points_into(q1, P, pts)
    for j in range(2):
        px, py = pts[2 * j], pts[2 * j + 1]
        elbow = -1.0 if j == 0 else 1.0
        off = 0.0 if j == 0 else math.pi
        r2 = px * px + py * py
        if not (1e-12 < r2 < 4.0 - 1e-9):
            return j + 1
        c2 = (r2 - 2.0) / 2.0
        s2 = elbow * math.sqrt(max(0.0, 1.0 - c2 * c2))
        t2 = math.atan2(s2, c2)
        t1 = math.atan2(py, px) - math.atan2(s2, 1.0 + c2)
        th[3 * j] = t1
        th[3 * j + 1] = t2
        th[3 * j + 2] = q1[2] + off - t1 - t2
    return 0


def _grip_points(q1: np.ndarray, p: CoopParams) -> tuple[np.ndarray, np.ndarray]:
    out = np.empty(4)
    _grip_points_into(np.ascontiguousarray(q1, dtype=float), packed(p), out)
    return out[:2], out[2:]


def inverse_kinematics(q1: np.ndarray, p: CoopParams) -> np.ndarray:
    """Joint angles (6,) holding the object at ``q1``; fixed elbow branches (seed-models §1.4, :func:`ik_into`).

    Raises
    ------
    KinematicsError
        If a grip point is out of reach (``|p_j| >= 2`` or ``|p_j| == 0``).
    """
    th = np.zeros(6)
    j = ik_into(np.ascontiguousarray(q1, dtype=float), packed(p), th)
    if j:
        pt = _grip_points(q1, p)[j - 1]
        r2 = float(pt @ pt)
        raise KinematicsError(
            f"arm {j} cannot reach its grip point ({pt[0]:.4g}, {pt[1]:.4g}) m: distance "
            f"{np.sqrt(r2):.4g} m is outside (0, 2) m"
        )
    return th


@kernel
def _A1_into(phi: float, P: np.ndarray, out: np.ndarray) -> None:
    """``A1 = d phi / d q1`` (6, 3)."""
    c, s = math.cos(phi), math.sin(phi)
    h = P[12]
    out[:] = 0.0
    out[0, 0] = out[1, 1] = out[2, 2] = out[3, 0] = out[4, 1] = out[5, 2] = 1.0
    out[0, 2] = h * s
    out[1, 2] = -h * c
    out[3, 2] = -h * s
    out[4, 2] = h * c


@kernel
def _A2_into(th: np.ndarray, out: np.ndarray) -> None:
    """``A2 = d phi / d q2`` (6, 6), block diagonal, per arm
    ``-[[-s1 - s12, -s12, 0], [c1 + c12, c12, 0], [1, 1, 1]]``."""
    out[:] = 0.0
    for j in range(2):
        t0, t1 = th[3 * j], th[3 * j + 1]
        s1, c1 = math.sin(t0), math.cos(t0)
        s12, c12 = math.sin(t0 + t1), math.cos(t0 + t1)
        k = 3 * j
        out[k, k] = -(-s1 - s12)
        out[k, k + 1] = s12
        out[k + 1, k] = -(c1 + c12)
        out[k + 1, k + 1] = -c12
        out[k + 2, k] = out[k + 2, k + 1] = out[k + 2, k + 2] = -1.0


@kernel
def _sym3_min_eig(A: np.ndarray) -> float:
    """Smallest eigenvalue of a symmetric 3x3 matrix, in closed form (trigonometric solution of
    the characteristic cubic: ``q + 2 p cos(acos(det((A - q I) / p) / 2) / 3 + 2 pi / 3)``)."""
    p1 = A[0, 1] ** 2 + A[0, 2] ** 2 + A[1, 2] ** 2
    q = (A[0, 0] + A[1, 1] + A[2, 2]) / 3.0
    p2 = (A[0, 0] - q) ** 2 + (A[1, 1] - q) ** 2 + (A[2, 2] - q) ** 2 + 2.0 * p1
    if p2 == 0.0:
        return q
    p = math.sqrt(p2 / 6.0)
    b00, b11, b22 = (A[0, 0] - q) / p, (A[1, 1] - q) / p, (A[2, 2] - q) / p
    b01, b02, b12 = A[0, 1] / p, A[0, 2] / p, A[1, 2] / p
    r = 0.5 * (b00 * (b11 * b22 - b12 * b12) - b01 * (b01 * b22 - b12 * b02) + b02 * (b01 * b12 - b11 * b02))
    r = min(1.0, max(-1.0, r))
    return q + 2.0 * p * math.cos(math.acos(r) / 3.0 + 2.0 * math.pi / 3.0)


@kernel
def sigma_min_into(th: np.ndarray, out: np.ndarray) -> None:
    """Smallest singular value of each arm's 3x3 block ``B`` of ``A2`` into ``out`` (2,):
    ``sqrt(lambda_min(B^T B))``."""
    a2 = np.empty((6, 6))
    _A2_into(th, a2)
    BtB = np.empty((3, 3))
    for j in range(2):
        k = 3 * j
        for a in range(3):
            for c in range(3):
                acc = 0.0
                for i in range(3):
                    acc += a2[k + i, k + a] * a2[k + i, k + c]
                BtB[a, c] = acc
        out[j] = math.sqrt(max(_sym3_min_eig(BtB), 0.0))


def A1(phi: float, p: CoopParams) -> np.ndarray:
    """``A1 = d phi / d q1`` (6, 3)."""
    out = np.empty((6, 3))
    _A1_into(float(phi), packed(p), out)
    return out


def A2(th: np.ndarray) -> np.ndarray:
    """``A2 = d phi / d q2`` (6, 6), block diagonal."""
    out = np.empty((6, 6))
    _A2_into(np.ascontiguousarray(th, dtype=float), out)
    return out


def jacobian(q1: np.ndarray, th: np.ndarray, p: CoopParams) -> np.ndarray:
    """``J = [I3; -A2^-1 A1]`` (9, 3): ``q' = J q1'``."""
    return np.vstack([np.eye(3), -np.linalg.solve(A2(th), A1(q1[2], p))])


@kernel
def _M_into(th: np.ndarray, P: np.ndarray, out: np.ndarray) -> None:
    """``M = blkdiag(diag(mo, mo, Io), M1, M2)`` (9, 9), ``Mj = [[m11, m12, a4], [m12, a3, a4], [a4, a4, a4]]``,
    ``m11 = a1 + 2 a2 cos th_j2 + a3``, ``m12 = a2 cos th_j2 + a3``."""
    out[:] = 0.0
    out[0, 0] = out[1, 1] = P[0]
    out[2, 2] = P[1]
    for j in range(2):
        a0, a1, a2, a3 = P[2 + 4 * j], P[3 + 4 * j], P[4 + 4 * j], P[5 + 4 * j]
        c2 = math.cos(th[3 * j + 1])
        m11 = a0 + 2 * a1 * c2 + a2
        m12 = a1 * c2 + a2
        k = 3 + 3 * j
        out[k, k], out[k, k + 1], out[k, k + 2] = m11, m12, a3
        out[k + 1, k], out[k + 1, k + 1], out[k + 1, k + 2] = m12, a2, a3
        out[k + 2, k], out[k + 2, k + 1], out[k + 2, k + 2] = a3, a3, a3


@kernel
def _C_into(th: np.ndarray, thd: np.ndarray, P: np.ndarray, out: np.ndarray) -> None:
    """``C(q, q')`` (9, 9), ``C0 = 0``, ``Cj = [[-h th_j2', -h (th_j1' + th_j2'), 0], [h th_j1', 0, 0], 0]``,
    ``h = a2 sin th_j2``."""
    out[:] = 0.0
    for j in range(2):
        h = P[3 + 4 * j] * math.sin(th[3 * j + 1])
        td0, td1 = thd[3 * j], thd[3 * j + 1]
        k = 3 + 3 * j
        out[k, k] = -h * td1
        out[k, k + 1] = -h * (td0 + td1)
        out[k + 1, k] = h * td0


@kernel
def _g_into(th: np.ndarray, P: np.ndarray, out: np.ndarray) -> None:
    """``g(q)`` (9,): ``g0 = [0, mo g, 0]``, ``gj = [(a1 c1 + a2 c12) g, a2 c12 g, 0]`` (l1 = 1 m)."""
    out[:] = 0.0
    g = P[10]
    out[1] = P[0] * g
    for j in range(2):
        a0, a1 = P[2 + 4 * j], P[3 + 4 * j]
        t0, t1 = th[3 * j], th[3 * j + 1]
        c1, c12 = math.cos(t0), math.cos(t0 + t1)
        out[3 + 3 * j] = (a0 * c1 + a1 * c12) * g
        out[4 + 3 * j] = a1 * c12 * g


def mass_matrix(th: np.ndarray, p: CoopParams) -> np.ndarray:
    """``M = blkdiag(diag(mo, mo, Io), M1, M2)`` (9, 9)."""
    out = np.empty((9, 9))
    _M_into(np.ascontiguousarray(th, dtype=float), packed(p), out)
    return out


def coriolis(th: np.ndarray, thd: np.ndarray, p: CoopParams) -> np.ndarray:
    """``C(q, q')`` (9, 9); ``C0 = 0``."""
    out = np.empty((9, 9))
    _C_into(np.ascontiguousarray(th, dtype=float), np.ascontiguousarray(thd, dtype=float), packed(p), out)
    return out


def gravity(th: np.ndarray, p: CoopParams) -> np.ndarray:
    """``g(q)`` (9,): ``g0 = [0, mo g, 0]``, ``gj = [(a1 c1 + a2 c12) g, a2 c12 g, 0]`` (l1 = 1 m)."""
    out = np.empty(9)
    _g_into(np.ascontiguousarray(th, dtype=float), packed(p), out)
    return out


@kernel
def configuration_into(q1: np.ndarray, q1d: np.ndarray, P: np.ndarray, th: np.ndarray, thd: np.ndarray,
                       J: np.ndarray, jdq: np.ndarray, M: np.ndarray, C: np.ndarray, gv: np.ndarray,
                       a1: np.ndarray, a2: np.ndarray) -> int:
    """The reduced model's matrices at ``(q1, q1')`` (3,), (3,).

    Outputs: joint angles ``th`` (6,) and velocities ``thd = -A2^-1 A1 q1'`` (6,),
    ``J = [I3; -A2^-1 A1]`` (9, 3), ``J' q1' = [0; -A2^-1 (A1' q1' + A2' q2')]`` (9,),
    ``M``, ``C`` (9, 9), ``g`` (9,), ``A1`` (6, 3), ``A2`` (6, 6) (each arm's block solved
    on its own: ``A2`` is block diagonal).

    Returns
    -------
    int
        0, or the arm (1, 2) out of reach (:func:`ik_into`; nothing else is written).
    """
    code = ik_into(q1, P, th)
    if code:
        return code
    _A1_into(q1[2], P, a1)
    _A2_into(th, a2)
    J[:] = 0.0
    J[0, 0] = J[1, 1] = J[2, 2] = 1.0
    rhs = np.empty(3)
    for j in range(2):
        blk = np.ascontiguousarray(a2[3 * j:3 * j + 3, 3 * j:3 * j + 3])
        for col in range(3):
            for i in range(3):
                rhs[i] = a1[3 * j + i, col]
            sol = solve(blk, rhs)
            for i in range(3):
                J[3 + 3 * j + i, col] = -sol[i]
    for i in range(6):
        thd[i] = J[3 + i, 0] * q1d[0] + J[3 + i, 1] * q1d[1] + J[3 + i, 2] * q1d[2]
    phid = q1d[2]
    h = P[12]
    cq, sq = math.cos(q1[2]), math.sin(q1[2])
    k = h * phid * phid
    a1dq = np.array([k * cq, k * sq, 0.0, k * -cq, k * -sq, 0.0])
    jdq[:3] = 0.0
    for j in range(2):
        t0, t1 = th[3 * j], th[3 * j + 1]
        w1, w12 = thd[3 * j], thd[3 * j] + thd[3 * j + 1]
        blk = np.ascontiguousarray(a2[3 * j:3 * j + 3, 3 * j:3 * j + 3])
        rhs[0] = a1dq[3 * j] + (math.cos(t0) * w1 ** 2 + math.cos(t0 + t1) * w12 ** 2)
        rhs[1] = a1dq[3 * j + 1] + (math.sin(t0) * w1 ** 2 + math.sin(t0 + t1) * w12 ** 2)
        rhs[2] = a1dq[3 * j + 2] + 0.0
        sol = solve(blk, rhs)
        for i in range(3):
            jdq[3 + 3 * j + i] = -sol[i]
    _M_into(th, P, M)
    _C_into(th, thd, P, C)
    _g_into(th, P, gv)
    return 0


@kernel
def accelerations_into(J: np.ndarray, M: np.ndarray, jdq: np.ndarray, C: np.ndarray, gv: np.ndarray,
                       q1d: np.ndarray, tau: np.ndarray, tau_d: np.ndarray, out: np.ndarray) -> None:
    """Reduced dynamics ``(J^T M J) q1'' = J^T([0; tau] - M J' q1' - C J q1' - g - tau_d)`` into ``out`` (3,).

    Shapes as :func:`configuration_into`; ``tau`` (6,), ``tau_d`` (9,).
    """
    qdot = np.empty(9)
    for i in range(9):
        qdot[i] = J[i, 0] * q1d[0] + J[i, 1] * q1d[1] + J[i, 2] * q1d[2]
    u = np.empty(9)
    for i in range(9):
        mj, cq = 0.0, 0.0
        for k in range(9):
            mj += M[i, k] * jdq[k]
            cq += C[i, k] * qdot[k]
        u[i] = ((tau[i - 3] if i >= 3 else 0.0) - mj) - cq - gv[i] - tau_d[i]
    JtM = np.empty((3, 9))
    for a in range(3):
        for k in range(9):
            acc = 0.0
            for i in range(9):
                acc += J[i, a] * M[i, k]
            JtM[a, k] = acc
    A = np.empty((3, 3))
    b = np.empty(3)
    for a in range(3):
        for c in range(3):
            acc = 0.0
            for k in range(9):
                acc += JtM[a, k] * J[k, c]
            A[a, c] = acc
        acc = 0.0
        for i in range(9):
            acc += J[i, a] * u[i]
        b[a] = acc
    sol = solve(A, b)
    for a in range(3):
        out[a] = sol[a]


@kernel
def coop_rhs(x: np.ndarray, u: np.ndarray, P: np.ndarray, out: np.ndarray) -> int:
    """``x' = [q1', q1'']`` (6,) of ``x = [q1, q1']`` (6,), ``u = [tau (6), tau_d (9)]``; 0, or the arm out of reach."""
    th, thd, J, jdq = np.empty(6), np.empty(6), np.empty((9, 3)), np.empty(9)
    M, C, gv, a1, a2 = np.empty((9, 9)), np.empty((9, 9)), np.empty(9), np.empty((6, 3)), np.empty((6, 6))
    q1d = x[3:]
    code = configuration_into(x[:3], q1d, P, th, thd, J, jdq, M, C, gv, a1, a2)
    if code:
        return code
    for i in range(3):
        out[i] = q1d[i]
    accelerations_into(J, M, jdq, C, gv, q1d, u[:6], u[6:], out[3:])
    return 0


@kernel
def coop_integrate(x: np.ndarray, u: np.ndarray, h: float, n_sub: int, P: np.ndarray, min_sigma: float,
                   out: np.ndarray) -> int:
    """``n_sub`` RK4 substeps of :func:`coop_rhs` over ``h``, inputs ``u`` (15,) held, into ``out`` (6,).

    After each substep whose state is finite the arms' conditioning is checked.

    Returns
    -------
    int
        0; 1 an arm out of reach (in a stage or at a substep's end); 2 an arm's smallest
        singular value below ``min_sigma``; 3 the state is not finite at the end.
    """
    hs = h / n_sub
    xc = out
    for i in range(6):
        xc[i] = x[i]
    k1, k2, k3, k4, xs = np.empty(6), np.empty(6), np.empty(6), np.empty(6), np.empty(6)
    th, sv = np.empty(6), np.empty(2)
    for _ in range(n_sub):
        if coop_rhs(xc, u, P, k1):
            return 1
        rk4_stage(xc, k1, 0.5 * hs, xs)
        if coop_rhs(xs, u, P, k2):
            return 1
        rk4_stage(xc, k2, 0.5 * hs, xs)
        if coop_rhs(xs, u, P, k3):
            return 1
        rk4_stage(xc, k3, hs, xs)
        if coop_rhs(xs, u, P, k4):
            return 1
        rk4_update(xc, k1, k2, k3, k4, hs, xc)
        finite = True
        for i in range(6):
            if not math.isfinite(xc[i]):
                finite = False
        if finite:
            if ik_into(xc[:3], P, th):
                return 1
            sigma_min_into(th, sv)
            if sv[0] < min_sigma or sv[1] < min_sigma:
                return 2
    for i in range(6):
        if not math.isfinite(xc[i]):
            return 3
    return 0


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
    """Joint angles and velocities and the matrices of the reduced model at ``(q1, q1')`` (:func:`configuration_into`).

    Raises
    ------
    KinematicsError
        If a grip point is out of reach.
    """
    q1 = np.ascontiguousarray(q1, dtype=float)
    th, thd, J, jdq = np.empty(6), np.empty(6), np.empty((9, 3)), np.empty(9)
    M, C, gv, a1, a2 = np.empty((9, 9)), np.empty((9, 9)), np.empty(9), np.empty((6, 3)), np.empty((6, 6))
    if configuration_into(q1, np.ascontiguousarray(q1d, dtype=float), packed(p), th, thd, J, jdq, M, C, gv, a1, a2):
        inverse_kinematics(q1, p)  # raises, naming the arm
    return Configuration(th, thd, J, jdq, M, C, gv, a1, a2)


def accelerations(cfg: Configuration, q1d: np.ndarray, tau: np.ndarray, tau_d: np.ndarray) -> np.ndarray:
    """Reduced dynamics: ``q1''`` (3,) (:func:`accelerations_into`)."""
    out = np.empty(3)
    f = np.ascontiguousarray
    accelerations_into(cfg.J, cfg.M, cfg.Jdot_q1d, cfg.C, cfg.gv, f(q1d, dtype=float), f(tau, dtype=float),
                       f(tau_d, dtype=float), out)
    return out


def rhs(t: float, x: np.ndarray, u: np.ndarray, p: CoopParams) -> np.ndarray:
    """``x' = f(t, x, u, params)``, ``x = [q1, q1']`` (6,), ``u = [tau (6), tau_d (9)]`` (:func:`coop_rhs`).

    Raises
    ------
    KinematicsError
        If a grip point is out of reach.
    """
    x = np.ascontiguousarray(x, dtype=float)
    out = np.empty(6)
    if coop_rhs(x, np.ascontiguousarray(u, dtype=float), packed(p), out):
        inverse_kinematics(x[:3], p)  # raises, naming the arm
    return out


@kernel
def constraint_force_into(J: np.ndarray, jdq: np.ndarray, M: np.ndarray, C: np.ndarray, gv: np.ndarray,
                          a2: np.ndarray, q1d: np.ndarray, q1dd: np.ndarray, tau: np.ndarray, tau_d: np.ndarray,
                          out: np.ndarray) -> None:
    """``lambda = A2^-T([M q'' + C q' + g + tau_d]_{4..9} - tau)`` (6,) into ``out``, ``q'' = J q1'' + J' q1'``
    (shapes as :func:`configuration_into`; each arm's block of ``A2^T`` solved on its own)."""
    qdd, qd = np.empty(9), np.empty(9)
    for i in range(9):
        qdd[i] = (J[i, 0] * q1dd[0] + J[i, 1] * q1dd[1] + J[i, 2] * q1dd[2]) + jdq[i]
        qd[i] = J[i, 0] * q1d[0] + J[i, 1] * q1d[1] + J[i, 2] * q1d[2]
    gen = np.empty(9)
    for i in range(9):
        mq, cq = 0.0, 0.0
        for k in range(9):
            mq += M[i, k] * qdd[k]
            cq += C[i, k] * qd[k]
        gen[i] = mq + cq + gv[i] + tau_d[i]
    blk, rhs = np.empty((3, 3)), np.empty(3)
    for j in range(2):
        for a in range(3):
            for b in range(3):
                blk[a, b] = a2[3 * j + b, 3 * j + a]
            rhs[a] = gen[3 + 3 * j + a] - tau[3 * j + a]
        sol = solve(blk, rhs)
        for a in range(3):
            out[3 * j + a] = sol[a]


@kernel
def internal_force_into(lam: np.ndarray, a1: np.ndarray, out: np.ndarray) -> None:
    """Internal part ``(I - A1 (A1^T A1)^-1 A1^T) lambda`` (6,) of ``lambda`` (6,), ``A1`` (6, 3), into ``out``."""
    b = np.empty(3)
    for a in range(3):
        acc = 0.0
        for i in range(6):
            acc += a1[i, a] * lam[i]
        b[a] = acc
    y = normal_solve(a1, b)
    for i in range(6):
        out[i] = lam[i] - (a1[i, 0] * y[0] + a1[i, 1] * y[1] + a1[i, 2] * y[2])


@kernel
def residual_of(q1: np.ndarray, th: np.ndarray, P: np.ndarray) -> float:
    """Largest absolute constraint violation ``|phi(q)|`` (angles wrapped to [-pi, pi))."""
    pts = np.empty(4)
    _grip_points_into(q1, P, pts)
    top = 0.0
    for j in range(2):
        t0, t1, t2 = th[3 * j], th[3 * j + 1], th[3 * j + 2]
        ang = q1[2] + (0.0 if j == 0 else math.pi)
        d_ang = (ang - (t0 + t1 + t2) + math.pi) % (2 * math.pi) - math.pi
        for v in (pts[2 * j] - (math.cos(t0) + math.cos(t0 + t1)), pts[2 * j + 1] - (math.sin(t0) + math.sin(t0 + t1)),
                  d_ang):
            a = abs(v)
            if a > top or a != a:  # NaN propagates
                top = a
    return top


@kernel
def _energy_of(x: np.ndarray, th: np.ndarray, J: np.ndarray, M: np.ndarray, P: np.ndarray) -> float:
    """``q'^T M q' / 2`` with ``q' = J q1'`` plus ``mo g y + g sum_j (a_j1 sin th_j1 + a_j2 sin th_j12)``."""
    qd = np.empty(9)
    for i in range(9):
        qd[i] = J[i, 0] * x[3] + J[i, 1] * x[4] + J[i, 2] * x[5]
    g = P[10]
    pot = P[0] * g * x[1]
    for j in range(2):
        t0, t1 = th[3 * j], th[3 * j + 1]
        pot += g * (P[2 + 4 * j] * math.sin(t0) + P[3 + 4 * j] * math.sin(t0 + t1))
    kin = 0.0
    for i in range(9):
        acc = 0.0
        for k in range(9):
            acc += M[i, k] * qd[k]
        kin += qd[i] * acc
    return 0.5 * kin + pot


@kernel
def energy_of(x: np.ndarray, P: np.ndarray) -> float:
    """Kinetic plus potential energy (J) at ``x = [q1, q1']`` (6,); NaN when an arm is out of reach."""
    th, thd, J, jdq = np.empty(6), np.empty(6), np.empty((9, 3)), np.empty(9)
    M, C, gv, a1, a2 = np.empty((9, 9)), np.empty((9, 9)), np.empty(9), np.empty((6, 3)), np.empty((6, 6))
    if configuration_into(x[:3], x[3:], P, th, thd, J, jdq, M, C, gv, a1, a2):
        return math.nan
    return _energy_of(x, th, J, M, P)


@kernel
def coop_outputs(x: np.ndarray, u: np.ndarray, P: np.ndarray, q1: np.ndarray, q1_dot: np.ndarray,
                 theta: np.ndarray, theta_dot: np.ndarray, lam_c: np.ndarray, lam_i: np.ndarray,
                 scal: np.ndarray) -> int:
    """The plant's outputs at ``x`` (6,) with inputs ``u = [tau (6), tau_d (9)]``: pose and velocity (3,),
    joint angles and velocities (6,), constraint force and its internal part (6,), ``scal = [residual,
    energy]`` (2,). Returns 0, or the arm out of reach (nothing written)."""
    th, thd, J, jdq = np.empty(6), np.empty(6), np.empty((9, 3)), np.empty(9)
    M, C, gv, a1, a2 = np.empty((9, 9)), np.empty((9, 9)), np.empty(9), np.empty((6, 3)), np.empty((6, 6))
    q1d = x[3:]
    code = configuration_into(x[:3], q1d, P, th, thd, J, jdq, M, C, gv, a1, a2)
    if code:
        return code
    q1dd = np.empty(3)
    accelerations_into(J, M, jdq, C, gv, q1d, u[:6], u[6:], q1dd)
    constraint_force_into(J, jdq, M, C, gv, a2, q1d, q1dd, u[:6], u[6:], lam_c)
    internal_force_into(lam_c, a1, lam_i)
    for i in range(3):
        q1[i] = x[i]
        q1_dot[i] = x[3 + i]
    for i in range(6):
        theta[i] = th[i]
        theta_dot[i] = thd[i]
    scal[0] = residual_of(x[:3], th, P)
    scal[1] = _energy_of(x, th, J, M, P)
    return 0


def constraint_force(cfg: Configuration, q1d: np.ndarray, q1dd: np.ndarray, tau: np.ndarray,
                     tau_d: np.ndarray) -> np.ndarray:
    """``lambda = A2^-T([M q'' + C q' + g + tau_d]_{4..9} - tau)`` (6,) (:func:`constraint_force_into`)."""
    out = np.empty(6)
    f = np.ascontiguousarray
    constraint_force_into(cfg.J, cfg.Jdot_q1d, cfg.M, cfg.C, cfg.gv, cfg.A2, f(q1d, dtype=float),
                          f(q1dd, dtype=float), f(tau, dtype=float), f(tau_d, dtype=float), out)
    return out


def internal_force(lam: np.ndarray, a1: np.ndarray) -> np.ndarray:
    """Internal part ``(I - A1 (A1^T A1)^-1 A1^T) lambda`` (6,): squeezes the object, moves nothing."""
    out = np.empty(6)
    internal_force_into(np.ascontiguousarray(lam, dtype=float), np.ascontiguousarray(a1, dtype=float), out)
    return out


def constraint_residual(q1: np.ndarray, th: np.ndarray, p: CoopParams) -> float:
    """Largest absolute constraint violation ``|phi(q)|`` (:func:`residual_of`)."""
    return float(residual_of(np.ascontiguousarray(q1, dtype=float), np.ascontiguousarray(th, dtype=float),
                             packed(p)))


def energy(x: np.ndarray, p: CoopParams) -> float:
    """Kinetic plus potential energy of the closed chain, J (:func:`energy_of`).

    Raises
    ------
    KinematicsError
        If a grip point is out of reach.
    """
    x = np.ascontiguousarray(x, dtype=float)
    e = float(energy_of(x, packed(p)))
    if math.isnan(e):
        inverse_kinematics(x[:3], p)  # raises, naming the arm
    return e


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
