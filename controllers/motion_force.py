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
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import numpy as np

from .errors import ControllerError, ParameterError
from .projection import projected_euler_step

__all__ = ["constraint_jacobians", "MotionForceConfig", "MotionForceController", "MotionForceOutput",
           "premise_basis", "chi_vector", "torque_distribution"]


def premise_basis(q1d: np.ndarray, centers: np.ndarray, width: float = 2.0) -> np.ndarray:
    """Normalised firing strengths of the 8 rules (seed 000 §4).

    ``mu_Xs(z_l) = exp(-width (z_l - c_l)^2)``, ``mu_Xn = 1 - mu_Xs``; rule ordering:
    premise 1 varies slowest, set ``s`` before ``n``. The strengths sum to 1 exactly.

    Parameters
    ----------
    q1d : ndarray, shape (3,)
    centers : ndarray, shape (3,)
        ``(1, 1, -0.25)`` in the seed.
    """
    mus = np.exp(-width * (np.asarray(q1d) - np.asarray(centers)) ** 2)
    pairs = [np.array([m, 1.0 - m]) for m in mus]
    xi = np.einsum("i,j,k->ijk", *pairs).reshape(-1)
    return xi / xi.sum()


def chi_vector(q1d: np.ndarray, q1d_dot: np.ndarray, q1d_ddot: np.ndarray) -> np.ndarray:
    """``chi`` (10,) of seed 000 §4."""
    v = q1d_dot
    return np.array([1.0, q1d[0], q1d[1], q1d[2], v[0] ** 2, v[1] ** 2, v[0] * v[1],
                     q1d_ddot[0], q1d_ddot[1], q1d_ddot[2]])


def constraint_jacobians(q1: np.ndarray, theta: np.ndarray, half: float = 0.5) -> tuple[np.ndarray, ...]:
    """``A1`` (6, 3), ``A2`` (6, 6) and ``J = [I3; -A2^-1 A1]`` (9, 3) from the measured
    pose and joint angles (the controller knows the geometry of the closed chain)."""
    c, s = np.cos(q1[2]), np.sin(q1[2])
    a1 = np.array([[1, 0, half * s], [0, 1, -half * c], [0, 0, 1],
                   [1, 0, -half * s], [0, 1, half * c], [0, 0, 1]], dtype=float)
    a2 = np.zeros((6, 6))
    for j in range(2):
        t = theta[3 * j:3 * j + 3]
        s1, c1, s12, c12 = np.sin(t[0]), np.cos(t[0]), np.sin(t[0] + t[1]), np.cos(t[0] + t[1])
        a2[3 * j:3 * j + 3, 3 * j:3 * j + 3] = -np.array([[-s1 - s12, -s12, 0.0], [c1 + c12, c12, 0.0],
                                                           [1.0, 1.0, 1.0]])
    J = np.vstack([np.eye(3), -np.linalg.solve(a2, a1)])
    return a1, a2, J


def torque_distribution(tau_g: np.ndarray, a1: np.ndarray, a2: np.ndarray) -> np.ndarray:
    """Joint torques ``tau = tau_g2 - A2^T (A1^T)^+ tau_g1`` (6,)."""
    lam_m = a1 @ np.linalg.solve(a1.T @ a1, tau_g[:3])
    return tau_g[3:] - a2.T @ lam_m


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
        self._theta = np.zeros((9 * self.n_rules, self.n_chi))
        self._e_lam = np.zeros(6)
        self._last: tuple[np.ndarray, ...] | None = None

    def control(self, q1: np.ndarray, q1_dot: np.ndarray, J: np.ndarray, a1: np.ndarray, a2: np.ndarray,
                lam_g: np.ndarray, q1d: np.ndarray, q1d_dot: np.ndarray, q1d_ddot: np.ndarray,
                squeeze: float) -> MotionForceOutput:
        """Control (32), (38) and the torque distribution; remembers what (33) and (28) need."""
        for name, v in (("q1", q1), ("q1_dot", q1_dot), ("lambda_I", lam_g), ("q1d", q1d),
                        ("q1d_dot", q1d_dot), ("q1d_ddot", q1d_ddot)):
            if not np.all(np.isfinite(v)):
                raise ControllerError(f"input {name} is not finite")
        cfg = self._cfg
        em = q1d - q1
        s = cfg.Lam @ em + q1d_dot - q1_dot
        c, sn = np.cos(q1[2]), np.sin(q1[2])
        lam_gd = squeeze * np.array([c, sn, 0.0, -c, -sn, 0.0])
        lam_t = lam_gd - lam_g
        xi = premise_basis(q1d, np.array(cfg.centers))
        chi = chi_vector(q1d, q1d_dot, q1d_ddot)
        fd_hat = (self._theta @ chi).reshape(9, self.n_rules) @ xi
        ydt_js = np.outer(J @ s, xi).reshape(-1)  # Yd^T J s (72,)
        # J^T Yd Yd^T J s = (xi^T xi) J^T J s
        aux = (cfg.Pm @ em + float((cfg.Lam @ em) @ (cfg.Lam @ em)) * (cfg.Psi_se @ s)
               + 0.5 * cfg.rho ** 2 * float(chi @ chi) * float(xi @ xi) * (J.T @ (J @ s)))
        a_full = np.hstack([a1, a2])
        tau_g = fd_hat.copy()
        tau_g[:3] += cfg.K @ s + aux
        tau_g -= a_full.T @ (lam_gd + cfg.kf * self._e_lam)
        tau = torque_distribution(tau_g, a1, a2)
        self._last = (ydt_js, chi, lam_t)
        return MotionForceOutput(tau=tau, tau_g=tau_g, em=em, s=s, force_error=lam_t, lam_gd=lam_gd,
                                 theta_norm_sq=float(np.sum(self._theta ** 2)))

    def adapt(self, h: float) -> None:
        """Integrate update law (33) and force filter (28) over ``h`` (explicit Euler)."""
        if self._last is None:
            raise ControllerError("adapt() called before control()")
        if not (math.isfinite(h) and h >= 0):
            raise ParameterError(f"step h must be finite and >= 0, got {h}")
        ydt_js, chi, lam_t = self._last
        cfg = self._cfg
        rate = cfg.gamma * np.outer(ydt_js, chi)
        self._theta = projected_euler_step(self._theta, rate, h, cfg.theta_bar, cfg.eps)
        self._e_lam = self._e_lam + h * (-cfg.eta1 * self._e_lam + cfg.eta2 * lam_t)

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
