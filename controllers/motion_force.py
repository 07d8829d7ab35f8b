"""Motion/force control of holonomic constrained systems: seed 000 Theorem 4.

Object pose ``q1`` (3), joints ``q2`` (6), ``J = [I3; -A2^-1 A1]`` (9 x 3). Errors
``em = q1d - q1``, ``q1a' = Lam em + q1d'``, ``s = q1a' - q1'``, force error
``lam~ = lam_gd - lam_g`` filtered by (28): ``e_lam' + eta1 e_lam = eta2 lam~``.

TS FFA over ``q1d`` (8 product rules, 2 sets per premise with ``mu_Xn = 1 - mu_Xs``):
``fd_hat = Yd Theta chi``, ``Yd = blkdiag(xi^T x 9)`` (9 x 72), ``Theta`` (72 x 10),
``chi = [1, q1d, q1d1'^2, q1d2'^2, q1d1' q1d2', q1d'']`` (10).

Control (32): ``tau_g = Yd Theta chi + E1 (K s + tau_a) - A^T (lam_gd + kf e_lam)``, E1 = [I3; 0];
auxiliary input (38): ``tau_a = Pm em + ||Lam em||^2 Psi_se s + (rho^2/2) chi^T chi J^T Yd Yd^T J s``;
update (33): ``Theta' = gamma Yd^T J s chi^T`` with smooth projection on tr(Theta^T Theta);
torque distribution: ``tau = tau_g2 - A2^T (A1^T)^+ tau_g1``, ``(A1^T)^+ = A1 (A1^T A1)^-1``.

With ``J^T A^T = 0`` and ``J^T E1 = I3``, premultiplying the closed loop by ``J^T`` gives
``Mbar s' = J^T (fd - fd_hat) - ... - K s - tau_a`` (the "+tau_a" printed in (35) is a sign
slip, seed-models §1.3).

The premise basis, ``chi``, the constraint Jacobians, the control law with the torque
distribution (:func:`motion_force_control`) and the update law with the force filter
(:func:`motion_force_adapt`) are compiled kernels (:mod:`controllers.jit`); the functions
and the controller class below call them.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import numpy as np

from .errors import ControllerError, ParameterError
from .jit import kernel
from .linalg import normal_solve, pairwise_sum, solve
from .projection import projected_euler_flat

__all__ = ["constraint_jacobians", "MotionForceConfig", "MotionForceController", "MotionForceOutput",
           "premise_basis", "chi_vector", "torque_distribution", "premise_basis_into", "chi_into",
           "constraint_jacobians_into", "torque_distribution_into", "motion_force_control", "motion_force_adapt"]


@kernel
def premise_basis_into(q1d: np.ndarray, centers: np.ndarray, width: float, xi: np.ndarray) -> None:
    """Normalised firing strengths (8,) of the 8 rules into ``xi`` (see :func:`premise_basis`)."""
    m = np.empty(3)
    for i in range(3):
        d = q1d[i] - centers[i]
        m[i] = math.exp(-width * d ** 2)
    for a in range(2):
        pa = m[0] if a == 0 else 1.0 - m[0]
        for b in range(2):
            pb = m[1] if b == 0 else 1.0 - m[1]
            for c in range(2):
                pc = m[2] if c == 0 else 1.0 - m[2]
                xi[4 * a + 2 * b + c] = pa * pb * pc
    total = pairwise_sum(xi)
    for r in range(8):
        xi[r] = xi[r] / total


@kernel
def chi_into(q1d: np.ndarray, q1d_dot: np.ndarray, q1d_ddot: np.ndarray, chi: np.ndarray) -> None:
    """``chi = [1, q1d, q1d1'^2, q1d2'^2, q1d1' q1d2', q1d'']`` (10,) into ``chi``."""
    chi[0] = 1.0
    chi[1], chi[2], chi[3] = q1d[0], q1d[1], q1d[2]
    chi[4] = q1d_dot[0] ** 2
    chi[5] = q1d_dot[1] ** 2
    chi[6] = q1d_dot[0] * q1d_dot[1]
    chi[7], chi[8], chi[9] = q1d_ddot[0], q1d_ddot[1], q1d_ddot[2]


@kernel
def constraint_jacobians_into(q1: np.ndarray, theta: np.ndarray, half: float, a1: np.ndarray, a2: np.ndarray,
                              J: np.ndarray) -> None:
    """``A1`` (6, 3), ``A2`` (6, 6) (block diagonal) and ``J = [I3; -A2^-1 A1]`` (9, 3) into the outputs
    (see :func:`constraint_jacobians`; each arm's block solved on its own)."""
    c, s = math.cos(q1[2]), math.sin(q1[2])
    a1[:] = 0.0
    a1[0, 0] = a1[1, 1] = a1[2, 2] = a1[3, 0] = a1[4, 1] = a1[5, 2] = 1.0
    a1[0, 2] = half * s
    a1[1, 2] = -half * c
    a1[3, 2] = -half * s
    a1[4, 2] = half * c
    a2[:] = 0.0
    J[:] = 0.0
    J[0, 0] = J[1, 1] = J[2, 2] = 1.0
    blk, rhs = np.empty((3, 3)), np.empty(3)
    for j in range(2):
        t0, t1 = theta[3 * j], theta[3 * j + 1]
        s1, c1, s12, c12 = math.sin(t0), math.cos(t0), math.sin(t0 + t1), math.cos(t0 + t1)
        k = 3 * j
        a2[k, k] = -(-s1 - s12)
        a2[k, k + 1] = s12
        a2[k + 1, k] = -(c1 + c12)
        a2[k + 1, k + 1] = -c12
        a2[k + 2, k] = a2[k + 2, k + 1] = a2[k + 2, k + 2] = -1.0
        for a in range(3):
            for b in range(3):
                blk[a, b] = a2[k + a, k + b]
        for col in range(3):
            for i in range(3):
                rhs[i] = a1[k + i, col]
            sol = solve(blk, rhs)
            for i in range(3):
                J[3 + k + i, col] = -sol[i]


@kernel
def torque_distribution_into(tau_g: np.ndarray, a1: np.ndarray, a2: np.ndarray, tau: np.ndarray) -> None:
    """Joint torques ``tau = tau_g2 - A2^T (A1^T)^+ tau_g1`` (6,) of ``tau_g`` (9,), ``(A1^T)^+ = A1 (A1^T A1)^-1``."""
    y = normal_solve(a1, tau_g[:3])
    lam_m = np.empty(6)
    for i in range(6):
        lam_m[i] = a1[i, 0] * y[0] + a1[i, 1] * y[1] + a1[i, 2] * y[2]
    for i in range(6):
        acc = 0.0
        for k in range(6):
            acc += a2[k, i] * lam_m[k]
        tau[i] = tau_g[3 + i] - acc


@kernel
def _mv3(A: np.ndarray, x: np.ndarray, out: np.ndarray) -> None:
    for i in range(3):
        out[i] = A[i, 0] * x[0] + A[i, 1] * x[1] + A[i, 2] * x[2]


@kernel
def motion_force_control(q1: np.ndarray, q1_dot: np.ndarray, J: np.ndarray, a1: np.ndarray, a2: np.ndarray,
                         lam_g: np.ndarray, q1d: np.ndarray, q1d_dot: np.ndarray, q1d_ddot: np.ndarray,
                         squeeze: float, prm: np.ndarray, theta: np.ndarray, e_lam: np.ndarray, tau: np.ndarray,
                         tau_g: np.ndarray, em: np.ndarray, s: np.ndarray, lam_t: np.ndarray, lam_gd: np.ndarray,
                         ydt_js: np.ndarray, chi: np.ndarray) -> float:
    """Control (32) with the auxiliary input (38) and the torque distribution (module docstring).

    Parameters
    ----------
    q1, q1_dot : ndarray, shape (3,)
        Measured pose and velocity.
    J, a1, a2 : ndarray, shapes (9, 3), (6, 3), (6, 6)
        :func:`constraint_jacobians_into`.
    lam_g : ndarray, shape (6,)
        Measured internal force.
    q1d, q1d_dot, q1d_ddot : ndarray, shape (3,)
        Desired pose and its derivatives.
    squeeze : float
        Desired squeeze magnitude.
    prm : ndarray, shape (41,)
        ``[Lam (9), K (9), Pm (9), Psi_se (9), rho, kf, centers (3)]`` (matrices row-major).
    theta : ndarray, shape (72, 10)
        TS FFA parameters; ``e_lam`` (6,) the force filter's state.
    tau, tau_g, em, s, lam_t, lam_gd : ndarray, shapes (6,), (9,), (3,), (3,), (6,), (6,)
        Outputs: torques, generalised torques, motion error, auxiliary error, force error
        ``lam_gd - lam_g``, desired internal force.
    ydt_js, chi : ndarray, shapes (72,), (10,)
        Outputs the update law needs: ``Yd^T J s`` and ``chi``.

    Returns
    -------
    float
        ``tr(Theta^T Theta)``.
    """
    Lam, K, Pm, Psi = prm[0:9].reshape(3, 3), prm[9:18].reshape(3, 3), prm[18:27].reshape(3, 3), \
        prm[27:36].reshape(3, 3)
    rho, kf = prm[36], prm[37]
    for i in range(3):
        em[i] = q1d[i] - q1[i]
    le = np.empty(3)
    _mv3(Lam, em, le)
    for i in range(3):
        s[i] = le[i] + q1d_dot[i] - q1_dot[i]
    c, sn = math.cos(q1[2]), math.sin(q1[2])
    lam_gd[0], lam_gd[1], lam_gd[2] = squeeze * c, squeeze * sn, squeeze * 0.0
    lam_gd[3], lam_gd[4], lam_gd[5] = squeeze * -c, squeeze * -sn, squeeze * 0.0
    for i in range(6):
        lam_t[i] = lam_gd[i] - lam_g[i]
    xi = np.empty(8)
    premise_basis_into(q1d, prm[38:41], 2.0, xi)
    chi_into(q1d, q1d_dot, q1d_ddot, chi)
    tc = np.empty(72)
    for i in range(72):
        acc = 0.0
        for j in range(10):
            acc += theta[i, j] * chi[j]
        tc[i] = acc
    js = np.empty(9)
    for i in range(9):
        js[i] = J[i, 0] * s[0] + J[i, 1] * s[1] + J[i, 2] * s[2]
    for i in range(9):
        acc = 0.0
        for r in range(8):
            acc += tc[8 * i + r] * xi[r]
            ydt_js[8 * i + r] = js[i] * xi[r]
        tau_g[i] = acc
    pe, ps, ks = np.empty(3), np.empty(3), np.empty(3)
    _mv3(Pm, em, pe)
    _mv3(Psi, s, ps)
    _mv3(K, s, ks)
    lele = le[0] * le[0] + le[1] * le[1] + le[2] * le[2]
    chichi = 0.0
    for j in range(10):
        chichi += chi[j] * chi[j]
    xixi = 0.0
    for r in range(8):
        xixi += xi[r] * xi[r]
    f = 0.5 * rho ** 2 * chichi * xixi
    for a in range(3):
        jtjs = 0.0
        for i in range(9):
            jtjs += J[i, a] * js[i]
        aux = pe[a] + lele * ps[a] + f * jtjs
        tau_g[a] += ks[a] + aux
    v = np.empty(6)
    for i in range(6):
        v[i] = lam_gd[i] + kf * e_lam[i]
    for k in range(9):
        acc = 0.0
        for i in range(6):
            acc += (a1[i, k] if k < 3 else a2[i, k - 3]) * v[i]
        tau_g[k] -= acc
    torque_distribution_into(tau_g, a1, a2, tau)
    sq = np.empty(theta.size)
    flat = theta.ravel()
    for i in range(flat.shape[0]):
        sq[i] = flat[i] * flat[i]
    return pairwise_sum(sq)


@kernel
def motion_force_adapt(theta: np.ndarray, e_lam: np.ndarray, ydt_js: np.ndarray, chi: np.ndarray,
                       lam_t: np.ndarray, h: float, prm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Update law (33) with smooth projection and force filter (28), explicit Euler over ``h``.

    ``Theta_new = clip(Theta + h Proj(gamma (Yd^T J s) chi^T))`` (72, 10) and
    ``e_lam_new = e_lam + h (-eta1 e_lam + eta2 lam~)`` (6,), new arrays; ``prm`` (5,) is
    ``[gamma, theta_bar, eps, eta1, eta2]``.
    """
    gamma, theta_bar, eps, eta1, eta2 = prm[0], prm[1], prm[2], prm[3], prm[4]
    n, m = ydt_js.shape[0], chi.shape[0]
    rate = np.empty(n * m)
    for i in range(n):
        for j in range(m):
            rate[i * m + j] = gamma * (ydt_js[i] * chi[j])
    new = projected_euler_flat(np.ascontiguousarray(theta).ravel(), rate, h, theta_bar, eps).reshape(n, m)
    e_new = np.empty(6)
    for i in range(6):
        e_new[i] = e_lam[i] + h * (-eta1 * e_lam[i] + eta2 * lam_t[i])
    return new, e_new


def premise_basis(q1d: np.ndarray, centers: np.ndarray, width: float = 2.0) -> np.ndarray:
    """Normalised firing strengths of the 8 rules (seed 000 §4) (:func:`premise_basis_into`).

    ``mu_Xs(z_l) = exp(-width (z_l - c_l)^2)``, ``mu_Xn = 1 - mu_Xs``; rule ordering:
    premise 1 varies slowest, set ``s`` before ``n``. The strengths sum to 1 exactly.

    Parameters
    ----------
    q1d : ndarray, shape (3,)
    centers : ndarray, shape (3,)
        ``(1, 1, -0.25)`` in the seed.
    """
    xi = np.empty(8)
    premise_basis_into(np.ascontiguousarray(q1d, dtype=float), np.ascontiguousarray(centers, dtype=float),
                       float(width), xi)
    return xi


def chi_vector(q1d: np.ndarray, q1d_dot: np.ndarray, q1d_ddot: np.ndarray) -> np.ndarray:
    """``chi`` (10,) of seed 000 §4 (:func:`chi_into`)."""
    chi = np.empty(10)
    f = np.ascontiguousarray
    chi_into(f(q1d, dtype=float), f(q1d_dot, dtype=float), f(q1d_ddot, dtype=float), chi)
    return chi


def constraint_jacobians(q1: np.ndarray, theta: np.ndarray, half: float = 0.5) -> tuple[np.ndarray, ...]:
    """``A1`` (6, 3), ``A2`` (6, 6) and ``J = [I3; -A2^-1 A1]`` (9, 3) from the measured
    pose and joint angles (the controller knows the geometry of the closed chain)."""
    a1, a2, J = np.empty((6, 3)), np.empty((6, 6)), np.empty((9, 3))
    constraint_jacobians_into(np.ascontiguousarray(q1, dtype=float), np.ascontiguousarray(theta, dtype=float),
                              float(half), a1, a2, J)
    return a1, a2, J


def torque_distribution(tau_g: np.ndarray, a1: np.ndarray, a2: np.ndarray) -> np.ndarray:
    """Joint torques ``tau = tau_g2 - A2^T (A1^T)^+ tau_g1`` (6,) (:func:`torque_distribution_into`)."""
    tau = np.empty(6)
    f = np.ascontiguousarray
    torque_distribution_into(f(tau_g, dtype=float), f(a1, dtype=float), f(a2, dtype=float), tau)
    return tau


@dataclass
class MotionForceConfig:
    """Gains of Theorem 4 (seed-models §1.3 GUESS values as defaults)."""

    Lam: np.ndarray
    K: np.ndarray
    Pm: np.ndarray
    Psi_se: np.ndarray
    rho: float = 1.0
    gamma: float = 10.0
    theta_bar: float = 1e4
    eps: float = 1e3
    kf: float = 1.0
    eta1: float = 10.0
    eta2: float = 10.0
    centers: tuple[float, float, float] = (1.0, 1.0, -0.25)

    def validate(self) -> None:
        for name in ("Lam", "K", "Pm"):
            a = np.asarray(getattr(self, name), dtype=float)
            if a.shape != (3, 3) or not np.allclose(a, a.T) or np.linalg.eigvalsh(a).min() <= 0:
                raise ParameterError(f"{name} must be a symmetric positive definite 3 x 3 matrix")
        ps = np.asarray(self.Psi_se, dtype=float)
        if ps.shape != (3, 3) or np.linalg.eigvalsh(0.5 * (ps + ps.T)).min() < 0:
            raise ParameterError("Psi_se must be a symmetric positive semidefinite 3 x 3 matrix")
        for name in ("rho", "gamma", "kf", "eta1", "eta2"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v >= 0):
                raise ParameterError(f"{name} must be finite and >= 0, got {v}")
        if not (self.theta_bar > self.eps > 0):
            raise ParameterError("need theta_bar > eps > 0")


@dataclass
class MotionForceOutput:
    """One control evaluation."""

    tau: np.ndarray
    tau_g: np.ndarray
    em: np.ndarray
    s: np.ndarray
    force_error: np.ndarray
    lam_gd: np.ndarray
    theta_norm_sq: float


class MotionForceController:
    """TS FFA motion/force controller of seed 000 Theorem 4 (see the module docstring)."""

    def __init__(self, config: MotionForceConfig) -> None:
        cfg = copy.deepcopy(config)
        for name in ("Lam", "K", "Pm", "Psi_se"):
            setattr(cfg, name, np.asarray(getattr(cfg, name), dtype=float))
        cfg.validate()
        self._cfg = cfg
        self.reset()

    n_rules = 8
    n_chi = 10

    @property
    def n_parameters(self) -> int:
        """``9 x 8 x 10 = 720`` tuning parameters."""
        return self._theta.size

    def reset(self) -> None:
        self._prm = None
        self._theta = np.zeros((9 * self.n_rules, self.n_chi))
        self._e_lam = np.zeros(6)
        self._last: tuple[np.ndarray, ...] | None = None

    def _params(self) -> tuple[np.ndarray, np.ndarray]:
        cfg = self._cfg
        prm = self.__dict__.get("_prm")
        if prm is None:
            prm = self._prm = (
                np.concatenate([cfg.Lam.ravel(), cfg.K.ravel(), cfg.Pm.ravel(), cfg.Psi_se.ravel(),
                                [cfg.rho, cfg.kf], np.asarray(cfg.centers, dtype=float)]),
                np.array([cfg.gamma, cfg.theta_bar, cfg.eps, cfg.eta1, cfg.eta2], dtype=float))
        return prm

    def control(self, q1: np.ndarray, q1_dot: np.ndarray, J: np.ndarray, a1: np.ndarray, a2: np.ndarray,
                lam_g: np.ndarray, q1d: np.ndarray, q1d_dot: np.ndarray, q1d_ddot: np.ndarray,
                squeeze: float) -> MotionForceOutput:
        """Control (32), (38) and the torque distribution (:func:`motion_force_control`); remembers
        what (33) and (28) need."""
        for name, v in (("q1", q1), ("q1_dot", q1_dot), ("lambda_I", lam_g), ("q1d", q1d),
                        ("q1d_dot", q1d_dot), ("q1d_ddot", q1d_ddot)):
            if not np.all(np.isfinite(v)):
                raise ControllerError(f"input {name} is not finite")
        f = np.ascontiguousarray
        tau, tau_g, em, s, lam_t, lam_gd = (np.empty(n) for n in (6, 9, 3, 3, 6, 6))
        ydt_js, chi = np.empty(9 * self.n_rules), np.empty(self.n_chi)
        nsq = motion_force_control(f(q1, dtype=float), f(q1_dot, dtype=float), f(J, dtype=float), f(a1, dtype=float),
                                   f(a2, dtype=float), f(lam_g, dtype=float), f(q1d, dtype=float),
                                   f(q1d_dot, dtype=float), f(q1d_ddot, dtype=float), float(squeeze),
                                   self._params()[0], self._theta, self._e_lam, tau, tau_g, em, s, lam_t, lam_gd,
                                   ydt_js, chi)
        self._last = (ydt_js, chi, lam_t)
        return MotionForceOutput(tau=tau, tau_g=tau_g, em=em, s=s, force_error=lam_t, lam_gd=lam_gd,
                                 theta_norm_sq=float(nsq))

    def adapt(self, h: float) -> None:
        """Integrate update law (33) and force filter (28) over ``h`` (explicit Euler, :func:`motion_force_adapt`)."""
        if self._last is None:
            raise ControllerError("adapt() called before control()")
        if not (math.isfinite(h) and h >= 0):
            raise ParameterError(f"step h must be finite and >= 0, got {h}")
        ydt_js, chi, lam_t = self._last
        self._theta, self._e_lam = motion_force_adapt(self._theta, self._e_lam, ydt_js, chi, lam_t, float(h),
                                                      self._params()[1])

    def snapshot(self) -> tuple[np.ndarray, np.ndarray, tuple[np.ndarray, ...] | None]:
        """The state by reference (:meth:`adapt` and :meth:`control` replace the arrays, never modify them)."""
        return self._theta, self._e_lam, self._last

    def restore(self, snap: tuple[np.ndarray, np.ndarray, tuple[np.ndarray, ...] | None]) -> None:
        """Back to a :meth:`snapshot`."""
        self._theta, self._e_lam, self._last = snap

    def get_state(self) -> dict[str, np.ndarray]:
        d = {"theta": self._theta.copy(), "e_lam": self._e_lam.copy(), "has_last": np.array(self._last is not None)}
        if self._last is not None:
            d["last_ydt_js"], d["last_chi"], d["last_lam_t"] = (a.copy() for a in self._last)
        return d

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        self._theta = np.array(state["theta"], dtype=float)
        self._e_lam = np.array(state["e_lam"], dtype=float)
        if bool(np.asarray(state["has_last"])):
            self._last = tuple(np.array(state[k], dtype=float) for k in ("last_ydt_js", "last_chi", "last_lam_t"))
        else:
            self._last = None
