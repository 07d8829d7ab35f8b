"""H-infinity feedback gain synthesis by LMI (cvxpy).

Derivation (reconstructed; the structure of LMI (15) of seed 000 and LMI (27) of
seed 001, whose constants are garbled or lost in the seed texts)
----------------------------------------------------------------------------------
Plant class in "M form": ``M(x) x'' = F(x, x') + u + w`` with ``M`` symmetric
positive definite (seed 000 (1) with n = 2; seed 001's ``x'' = f + G u + w`` is
multiplied by ``M = G^{-1}``).  Errors ``e = xd - x`` (m,), ``s = e' + Lam e`` (m,),
``eo = [e; s]`` (2m,).  With ``u = u_ff_hat + K s + (nonlinear damper)`` the error
dynamics are::

    e'   = -Lam e + s
    M s' = -K s + Delta(x, xd) + wa - (damper terms)

``Delta`` is the state-dependent mismatch between the ideal feedback-linearising law
and its feed-forward value (it vanishes at ``eo = 0``; the ``(1/2) M' s`` term is
included in it), and ``wa`` lumps the fuzzy approximation error and the disturbance.
Assume the linear bound ``||Delta||^2 <= eo^T Psi_e eo`` (see
:func:`estimate_mismatch_bound`).

The attenuation constant ``c(rho1)`` (papers' convention)
~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~~
Both papers state the result as "``wa`` is attenuated to a prescribed level
``1/rho``": the L2 gain from ``wa`` to the weighted error is at most ``1/rho1``, so the
criterion carries ``(1/rho1^2) int ||wa||^2`` (seed 000 (16)-(17), seed 001 (28)), and a
larger ``rho1`` is a *stronger* attenuation.  Seed 000 Theorem 4 prints the same
convention explicitly in ``Ka = K - (rho^2/4 + 1/(2 kappa^2)) I - Psi_s`` (39).  The
constant follows from Young's inequality ``a^T b <= alpha ||a||^2 + ||b||^2/(4 alpha)``
with ``alpha`` chosen so that the ``wa`` term has weight ``1/rho1^2``:

1. ``s^T wa <= alpha ||s||^2 + (1/(4 alpha)) ||wa||^2``          (Young, any alpha > 0)
2. ``1/(4 alpha) = 1/rho1^2``  =>  ``alpha = rho1^2 / 4``
3. hence ``s^T wa <= c(rho1) ||s||^2 + (1/rho1^2) ||wa||^2`` with
   ``c(rho1) = rho1^2 / 4``, the ``rho^2/4`` of Theorem 4's ``Ka``.

(An earlier version used ``c = 1/(2 rho1^2)`` with ``(rho1^2/2) int ||wa||^2``, i.e. the
level ``rho1`` instead of ``1/rho1``; at the pendulum's ``rho1 = 0.5`` that is
``c = 2`` against ``0.0625`` and raised ``K`` from about 17.06 to 18.93.)  The
mismatch term takes ``s^T Delta <= 1/2 ||s||^2 + 1/2 eo^T Psi_e eo`` (Young with
``alpha = 1/2``).

With ``V = 1/2 e^T P e + 1/2 s^T M s`` and a damper with non-negative scalar gain,
``V' <= eo^T N eo + (1/rho1^2) ||wa||^2`` where::

    N = [[-(1/2)(P Lam + Lam^T P), (1/2) P                  ],
         [ (1/2) P,                -K + (c(rho1) + 1/2) I    ]] + (1/2) Psi_e.

Design LMI: find ``P = P^T >> 0``, ``K = K^T >> 0`` with ``N + Q << 0``.  Then
``V' <= -eo^T Q eo + (1/rho1^2) ||wa||^2`` and integrating gives the H-infinity
tracking criterion (seed 001 (28)/(32), seed 000 (16))::

    int_0^T eo^T Q eo dt <= V(0) + (1 / rho1^2) int_0^T ||wa||^2 dt.

In the notation of seed 000 LMI (15) the s-s block is ``-Kr`` with
``Kr = K - Psi_s - c(rho1) I`` (here ``Psi_s`` collects the ``1/2 I`` and the s-s
block of ``Psi_e / 2``).  Strict inequalities are imposed with margins
``P >> eps I``, ``K >> eps I``, ``N + Q << -eps I``; among the feasible gains the
smallest is chosen by minimising ``trace(K) + 1e-3 trace(P)``.

Since ``K`` enters only the s-s block, the LMI is feasible whenever ``-Lam`` is
Hurwitz (pick ``P`` large from a Lyapunov equation, then ``K`` large by a Schur
complement); an optional upper bound ``K << k_max I`` (actuator authority) can make
it infeasible.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import DesignError, ParameterError

__all__ = [
    "MotionForceDesign",
    "design_motion_force_gains",
    "lmi39_matrix",
    "HinfDesign",
    "design_hinf_gain",
    "estimate_mismatch_bound",
    "lmi_matrix",
    "sample_mismatch_jacobians",
]

logger = logging.getLogger(__name__)


def _cvxpy() -> Any:
    """Import cvxpy on first use: FMUs import this package at run time and never design."""
    import cvxpy

    return cvxpy

_OK_STATUSES = ("optimal", "optimal_inaccurate")
_MAX_JACOBIAN_SAMPLES = 200


@dataclass(frozen=True)
class HinfDesign:
    """Result of :func:`design_hinf_gain`.

    Attributes
    ----------
    K : ndarray, shape (m, m)
        H-infinity feedback gain (symmetric positive definite); ``u_hinf = K s``.
    P : ndarray, shape (m, m)
        Lyapunov weight on ``e`` (symmetric positive definite).
    rho1 : float
        Attenuation level.
    c_rho : float
        ``c(rho1) = rho1^2 / 4`` (attenuation level ``1/rho1``, module docstring).
    Q : ndarray, shape (2m, 2m)
        Performance weight on ``eo``.
    Psi_e : ndarray, shape (2m, 2m)
        Mismatch bound ``||Delta||^2 <= eo^T Psi_e eo``.
    Lam : ndarray, shape (m, m)
        Sliding-surface matrix.
    max_eig : float
        Largest eigenvalue of ``N + Q`` at the solution (< 0).
    solver : str
        Solver that produced the solution.
    status : str
        cvxpy status string.
    """

    K: np.ndarray
    P: np.ndarray
    rho1: float
    c_rho: float
    Q: np.ndarray
    Psi_e: np.ndarray
    Lam: np.ndarray
    max_eig: float
    solver: str = ""
    status: str = ""

    def to_dict(self) -> dict[str, Any]:
        """Plain (JSON-serialisable) representation: arrays become nested lists."""
        return {
            "K": np.asarray(self.K).tolist(),
            "P": np.asarray(self.P).tolist(),
            "rho1": float(self.rho1),
            "c_rho": float(self.c_rho),
            "Q": np.asarray(self.Q).tolist(),
            "Psi_e": np.asarray(self.Psi_e).tolist(),
            "Lam": np.asarray(self.Lam).tolist(),
            "max_eig": float(self.max_eig),
            "solver": self.solver,
            "status": self.status,
        }


def _c_rho(rho1: float) -> float:
    """``c(rho1) = rho1^2 / 4``: Young's inequality with the ``wa`` weight ``1/rho1^2``."""
    return 0.25 * rho1 * rho1


def _as_matrix(name: str, value: Any, shape: tuple[int, int]) -> np.ndarray:
    a = np.atleast_2d(np.asarray(value, dtype=float))
    if a.shape != shape:
        raise ParameterError(f"{name} must have shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ParameterError(f"{name} must be finite")
    return a


def _check_psd(name: str, a: np.ndarray, *, strict: bool = False) -> np.ndarray:
    scale = max(1.0, float(np.max(np.abs(a))))
    if not np.allclose(a, a.T, rtol=0.0, atol=1e-10 * scale):
        raise ParameterError(f"{name} must be symmetric")
    sym = 0.5 * (a + a.T)
    wmin = float(np.linalg.eigvalsh(sym).min())
    if strict and not wmin > 0:
        raise ParameterError(f"{name} must be positive definite, min eigenvalue {wmin:.3g}")
    if not strict and wmin < -1e-10 * scale:
        raise ParameterError(f"{name} must be positive semidefinite, min eigenvalue {wmin:.3g}")
    return sym


def _check_lam(Lam: Any) -> np.ndarray:
    lam = np.atleast_2d(np.asarray(Lam, dtype=float))
    if lam.ndim != 2 or lam.shape[0] != lam.shape[1]:
        raise ParameterError(f"Lam must be a square (m, m) matrix, got shape {lam.shape}")
    if not np.all(np.isfinite(lam)):
        raise ParameterError("Lam must be finite")
    re = np.linalg.eigvals(lam).real
    if not re.min() > 0:
        raise ParameterError(
            "Lam must have eigenvalues with positive real parts (-Lam Hurwitz, so that "
            f"e' = -Lam e + s is stable), got min real part {re.min():.3g}"
        )
    return lam


def lmi_matrix(
    K: np.ndarray,
    P: np.ndarray,
    Lam: np.ndarray,
    rho1: float,
    Q: np.ndarray,
    Psi_e: np.ndarray,
) -> np.ndarray:
    """Numeric value of ``N + Q`` (reconstructed LMI, structure of seed 000 (15)).

    Parameters
    ----------
    K, P, Lam : ndarray, shape (m, m)
    rho1 : float
        Attenuation level, > 0.
    Q, Psi_e : ndarray, shape (2m, 2m)

    Returns
    -------
    ndarray, shape (2m, 2m)
        ``[[-(P Lam + Lam^T P)/2, P/2], [P/2, -K + (c(rho1) + 1/2) I]] + Psi_e/2 + Q``,
        with ``c(rho1) = rho1^2/4``; the design requires it negative definite.
    """
    Kn = np.atleast_2d(np.asarray(K, dtype=float))
    Pn = np.atleast_2d(np.asarray(P, dtype=float))
    Ln = np.atleast_2d(np.asarray(Lam, dtype=float))
    m = Kn.shape[0]
    Qn = np.atleast_2d(np.asarray(Q, dtype=float))
    Psn = np.atleast_2d(np.asarray(Psi_e, dtype=float))
    if not (rho1 > 0):
        raise ParameterError(f"rho1 must be > 0, got {rho1}")
    c = _c_rho(float(rho1))
    ee = -0.5 * (Pn @ Ln + Ln.T @ Pn)
    ss = -Kn + (c + 0.5) * np.eye(m)
    n = np.block([[ee, 0.5 * Pn], [0.5 * Pn.T, ss]]) + 0.5 * Psn + Qn
    return 0.5 * (n + n.T)


def _solver_candidates(solver: str | None) -> list[str]:
    cp = _cvxpy()
    installed = set(cp.installed_solvers())
    if solver is not None:
        if solver.upper() not in installed:
            raise ParameterError(
                f"solver {solver!r} is not installed; installed: {sorted(installed)}"
            )
        return [solver.upper()]
    cands = [s for s in ("CLARABEL", "SCS") if s in installed]
    if not cands:
        raise DesignError("no SDP solver available: install CLARABEL or SCS for cvxpy")
    return cands


def design_hinf_gain(
    Lam: np.ndarray,
    rho1: float,
    Q: np.ndarray,
    Psi_e: np.ndarray,
    *,
    eps: float = 1e-6,
    solver: str | None = None,
    k_max: float | None = None,
) -> HinfDesign:
    """Solve the H-infinity gain LMI: ``P >> 0, K >> 0, N + Q << 0`` (reconstructed).

    See the module docstring for the derivation; the result guarantees
    ``int eo^T Q eo dt <= V(t0) + (1/rho1^2) int ||wa||^2 dt`` (seed 001 (28)/(32),
    seed 000 (16)) under the mismatch bound ``||Delta||^2 <= eo^T Psi_e eo``.

    Parameters
    ----------
    Lam : ndarray, shape (m, m)
        Sliding-surface matrix; ``-Lam`` must be Hurwitz.
    rho1 : float
        Attenuation parameter, > 0 (level ``1/rho1``).  Larger ``rho1`` means stronger
        attenuation and a larger gain (``c(rho1) = rho1^2/4`` enters the s-s block).
    Q : ndarray, shape (2m, 2m)
        Symmetric positive semidefinite weight on ``eo = [e; s]``.
    Psi_e : ndarray, shape (2m, 2m)
        Symmetric positive semidefinite mismatch bound.
    eps : float, optional
        Margin for the strict inequalities, > 0.
    solver : str, optional
        cvxpy solver name; default tries CLARABEL, then SCS.
    k_max : float, optional
        If given, additionally impose ``K << k_max I`` (actuator authority).

    Returns
    -------
    HinfDesign

    Raises
    ------
    ParameterError
        Invalid shapes, non-finite values, ``rho1 <= 0``, ``Q``/``Psi_e`` not PSD,
        ``-Lam`` not Hurwitz, ``eps <= 0``.
    DesignError
        Solver status other than optimal / optimal_inaccurate, solver failure, or the
        numeric check ``max eig(N + Q) < 0`` (and ``P, K > 0``) fails.
    """
    cp = _cvxpy()
    lam = _check_lam(Lam)
    m = lam.shape[0]
    if not (isinstance(rho1, (int, float, np.floating)) and math.isfinite(rho1) and rho1 > 0):
        raise ParameterError(f"rho1 must be a finite number > 0, got {rho1}")
    rho1 = float(rho1)
    q = _check_psd("Q", _as_matrix("Q", Q, (2 * m, 2 * m)))
    psi = _check_psd("Psi_e", _as_matrix("Psi_e", Psi_e, (2 * m, 2 * m)))
    if not (math.isfinite(eps) and eps > 0):
        raise ParameterError(f"eps must be finite and > 0, got {eps}")
    if k_max is not None and not (math.isfinite(k_max) and k_max > eps):
        raise ParameterError(f"k_max must be finite and > eps, got {k_max}")
    c = _c_rho(rho1)

    P = cp.Variable((m, m), symmetric=True, name="P")
    K = cp.Variable((m, m), symmetric=True, name="K")
    eye_m = np.eye(m)
    ee = -0.5 * (P @ lam + lam.T @ P)
    ss = -K + (c + 0.5) * eye_m
    n_expr = cp.bmat([[ee, 0.5 * P], [0.5 * P, ss]]) + 0.5 * psi + q
    n_sym = 0.5 * (n_expr + n_expr.T)
    cons = [P >> eps * eye_m, K >> eps * eye_m, n_sym << -eps * np.eye(2 * m)]
    if k_max is not None:
        cons.append(K << k_max * eye_m)
    prob = cp.Problem(cp.Minimize(cp.trace(K) + 1e-3 * cp.trace(P)), cons)

    hint = "try a smaller rho1 or smaller Q" + (" or a larger k_max" if k_max is not None else "")
    last_problem = ""
    for name in _solver_candidates(solver):
        try:
            prob.solve(solver=name)
        except cp.error.SolverError as exc:
            last_problem = f"solver {name} failed ({exc})"
            logger.warning("LMI (15): %s", last_problem)
            continue
        status = str(prob.status)
        if status not in _OK_STATUSES:
            if status in ("infeasible", "infeasible_inaccurate", "unbounded"):
                raise DesignError(
                    f"LMI (15) infeasible for rho1={rho1:g}: solver status {status}; {hint}"
                )
            last_problem = f"solver {name} returned status {status}"
            logger.warning("LMI (15): %s", last_problem)
            continue
        if P.value is None or K.value is None:
            last_problem = f"solver {name} returned status {status} without a solution"
            continue
        Pv = 0.5 * (P.value + P.value.T)
        Kv = 0.5 * (K.value + K.value.T)
        max_eig = float(np.linalg.eigvalsh(lmi_matrix(Kv, Pv, lam, rho1, q, psi)).max())
        pmin = float(np.linalg.eigvalsh(Pv).min())
        kmin = float(np.linalg.eigvalsh(Kv).min())
        if max_eig < 0 and pmin > 0 and kmin > 0:
            design = HinfDesign(
                K=Kv, P=Pv, rho1=rho1, c_rho=c, Q=q, Psi_e=psi, Lam=lam.copy(),
                max_eig=max_eig, solver=name, status=status,
            )
            logger.info(
                "LMI (15) solved by %s (%s): rho1=%g, eig(K)=%s, eig(P)=%s, "
                "max eig(N+Q)=%.3g",
                name, status, rho1, np.linalg.eigvalsh(Kv), np.linalg.eigvalsh(Pv), max_eig,
            )
            return design
        last_problem = (
            f"solver {name} ({status}) solution fails the numeric check: "
            f"max eig(N+Q)={max_eig:.3g}, min eig(P)={pmin:.3g}, min eig(K)={kmin:.3g}"
        )
        logger.warning("LMI (15): %s", last_problem)
    raise DesignError(f"LMI (15) not solved for rho1={rho1:g}: {last_problem}; {hint}")


def estimate_mismatch_bound(jacobians: np.ndarray, *, margin: float = 1.1) -> np.ndarray:
    """Smallest-trace ``Psi_e >= L_i^T L_i`` over sampled mismatch Jacobians.

    With ``L_i = dDelta/d eo`` at sample ``i`` (from :func:`sample_mismatch_jacobians`),
    ``||Delta||^2 = eo^T L^T L eo + O(||eo||^3) <= eo^T Psi_e eo`` to first order in
    ``eo`` over the sampled region of the desired trajectory; ``margin`` inflates the
    bound to cover unsampled points (the ``Psi`` bound (4) of seed 000 estimated by
    sampling).  Solved as an SDP: minimise ``trace(Psi)`` s.t. ``Psi >> L_i^T L_i``.
    If more than 200 samples are given, only the 200 with the largest spectral norm
    ``||L_i||_2`` are kept (the others are usually dominated).

    Parameters
    ----------
    jacobians : ndarray, shape (N, m, 2m)
        Sampled Jacobians ``L_i``.
    margin : float, optional
        Multiplicative safety factor, >= 1 recommended, > 0 required.

    Returns
    -------
    ndarray, shape (2m, 2m)
        Symmetric positive semidefinite ``Psi_e``.
    """
    cp = _cvxpy()
    J = np.asarray(jacobians, dtype=float)
    if J.ndim != 3 or J.shape[2] != 2 * J.shape[1] or J.shape[0] < 1:
        raise ParameterError(f"jacobians must have shape (N, m, 2m) with N >= 1, got {J.shape}")
    if not np.all(np.isfinite(J)):
        raise ParameterError("jacobians must be finite")
    if not (math.isfinite(margin) and margin > 0):
        raise ParameterError(f"margin must be finite and > 0, got {margin}")
    if J.shape[0] > _MAX_JACOBIAN_SAMPLES:
        norms = np.linalg.norm(J, ord=2, axis=(1, 2))
        keep = np.argsort(norms)[-_MAX_JACOBIAN_SAMPLES:]
        J = J[keep]
    n2 = J.shape[2]
    grams = [L.T @ L for L in J]
    Psi = cp.Variable((n2, n2), symmetric=True, name="Psi_e")
    cons = [Psi >> 0] + [Psi >> 0.5 * (g + g.T) for g in grams]
    prob = cp.Problem(cp.Minimize(cp.trace(Psi)), cons)
    for name in _solver_candidates(None):
        try:
            prob.solve(solver=name)
        except cp.error.SolverError as exc:
            logger.warning("mismatch bound: solver %s failed (%s)", name, exc)
            continue
        if str(prob.status) in _OK_STATUSES and Psi.value is not None:
            out = 0.5 * (Psi.value + Psi.value.T)
            # Remove solver round-off so the bound holds exactly before the margin.
            worst = max(float(np.linalg.eigvalsh(g - out).max()) for g in grams)
            if worst > 0:
                out = out + worst * np.eye(n2)
            out = margin * out
            logger.info("mismatch bound Psi_e: eig=%s", np.linalg.eigvalsh(out))
            return out
    raise DesignError("mismatch bound SDP not solved by any available solver")


def sample_mismatch_jacobians(
    delta_fn: Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray],
    Lam: np.ndarray,
    samples: np.ndarray,
    *,
    h: float = 1e-6,
) -> np.ndarray:
    """Finite-difference Jacobians of the mismatch ``Delta`` w.r.t. ``eo = [e; s]`` at 0.

    For each sample ``(xd, xd', xd'')`` the state is parametrised by ``eo``: from
    ``e = xd - x`` and ``s = e' + Lam e``, ``x = xd - e`` and ``x' = xd' - (s - Lam e)``.
    The Jacobian of ``eo -> delta_fn(x, x', xd, xd', xd'')`` at ``eo = 0`` is taken by
    central differences with step ``h``.  For seed 000/001 plants in M form a natural
    choice is ``Delta = M(x)(xd'' + Lam e') - F(x, x') - [M(xd) xd'' - F(xd, xd')]``.

    Parameters
    ----------
    delta_fn : callable
        ``delta_fn(x, xdot, xd, xd_dot, xd_ddot) -> ndarray (m,)``; all arguments (m,).
    Lam : ndarray, shape (m, m)
    samples : ndarray, shape (N, 3, m)
        Rows ``[xd, xd', xd'']`` of the desired trajectory.
    h : float, optional
        Finite-difference step.

    Returns
    -------
    ndarray, shape (N, m, 2m)
        ``L_i = dDelta/d eo`` for every sample.
    """
    S = np.asarray(samples, dtype=float)
    if S.ndim != 3 or S.shape[1] != 3:
        raise ParameterError(f"samples must have shape (N, 3, m), got {S.shape}")
    m = S.shape[2]
    lam = _as_matrix("Lam", Lam, (m, m))
    if not (math.isfinite(h) and h > 0):
        raise ParameterError(f"h must be finite and > 0, got {h}")
    out = np.empty((S.shape[0], m, 2 * m))
    eye = np.eye(2 * m)
    for i, (xd, xdd, xddd) in enumerate(S):
        def g(eo: np.ndarray, xd: np.ndarray = xd, xdd: np.ndarray = xdd,
              xddd: np.ndarray = xddd) -> np.ndarray:
            e, s = eo[:m], eo[m:]
            x = xd - e
            xdot = xdd - (s - lam @ e)
            val = np.asarray(delta_fn(x, xdot, xd, xdd, xddd), dtype=float).reshape(-1)
            if val.shape != (m,):
                raise ParameterError(f"delta_fn must return shape ({m},), got {val.shape}")
            return val

        for k in range(2 * m):
            out[i, :, k] = (g(h * eye[k]) - g(-h * eye[k])) / (2.0 * h)
    if not np.all(np.isfinite(out)):
        raise ParameterError("delta_fn produced non-finite Jacobian entries")
    return out


@dataclass(frozen=True)
class MotionForceDesign:
    """Result of :func:`design_motion_force_gains` (LMI (39) of seed 000).

    Attributes
    ----------
    K, Pm : ndarray, shape (n - m, n - m)
        Motion gain and the ``Pm`` of the auxiliary input (38).
    kappa : float
        The ``kappa`` of (37) chosen by the criterion (smallest ``||K Lam + Pm||_2``).
    min_eig : float
        Smallest eigenvalue of the left-hand side of (39) at the solution (>= 0).
    kappas_tried : tuple of float
        The ``kappa`` grid.
    traces : tuple of (float or None)
        ``trace(K)`` per ``kappa`` (None: infeasible).
    scores : tuple of (float or None)
        The criterion ``||K Lam + Pm||_2`` per ``kappa`` (None: infeasible).
    """

    K: np.ndarray
    Pm: np.ndarray
    kappa: float
    min_eig: float
    kappas_tried: tuple[float, ...]
    traces: tuple[float | None, ...]
    scores: tuple[float | None, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        return {"K": self.K.tolist(), "Pm": self.Pm.tolist(), "kappa": self.kappa, "min_eig": self.min_eig,
                "kappas_tried": list(self.kappas_tried), "traces": list(self.traces),
                "scores": list(self.scores), "criterion": "min ||K Lam + Pm||_2"}


def lmi39_matrix(K: np.ndarray, Pm: np.ndarray, Lam: np.ndarray, rho: float, kappa: float, Q: np.ndarray,
                 Psi_e: np.ndarray, Psi_s: np.ndarray, Psi_J: np.ndarray, *, pm_weight: float = 1.0) -> np.ndarray:
    """Numeric left-hand side of LMI (39) (9 x 9 for m = 3); it must be positive semidefinite.

    ``pm_weight`` multiplies the ``Lam^T Pm + Pm Lam`` of ``Kp``: 1 as (39) prints it, 1/2
    for ``V = 1/2 s^T M s + 1/2 em^T Pm em`` with ``tau_a = Pm em`` (see
    :func:`design_motion_force_gains`).
    """
    m = K.shape[0]
    eye = np.eye(m)
    Ka = K - (rho ** 2 / 4 + 1 / (2 * kappa ** 2)) * eye - Psi_s
    Kp = Lam.T @ Ka @ Lam + pm_weight * (Lam.T @ Pm + Pm @ Lam) - Psi_e
    w, v = np.linalg.eigh(0.5 * (Psi_J + Psi_J.T))
    sq = v @ np.diag(np.sqrt(np.clip(w, 0, None))) @ v.T
    Q11, Q21, Q22 = Q[:m, :m], Q[m:, :m], Q[m:, m:]
    top = np.hstack([Kp - Q11, Lam.T @ Ka - Q21.T, kappa * sq / math.sqrt(2)])
    mid = np.hstack([Ka @ Lam - Q21, Ka - Q22, np.zeros((m, m))])
    bot = np.hstack([(kappa * sq / math.sqrt(2)).T, np.zeros((m, m)), eye])
    return np.vstack([top, mid, bot])


def design_motion_force_gains(
    Lam: np.ndarray,
    rho: float,
    Q: np.ndarray,
    Psi_e: np.ndarray,
    Psi_s: np.ndarray,
    Psi_J: np.ndarray,
    kappas: tuple[float, ...] = tuple(2.0 ** (k / 2) for k in range(-8, 7)),
    *,
    eps: float = 1e-6,
    pm_weight: float = 1.0,
) -> MotionForceDesign:
    """Solve LMI (39) of seed 000 for ``K, Pm >> 0`` over a grid of ``kappa`` (cvxpy).

    The weight of ``Pm``. With the auxiliary input (38), ``tau_a = Pm em + ...``, and
    ``V = 1/2 s^T M s + 1/2 em^T Pm em + tr(Theta~^T Theta~)/(2 gamma)`` (the halves of the
    proof of Theorem 4, partly lost in the seed text), ``em' = -Lam em + s`` gives::

        d/dt (1/2 em^T Pm em) - s^T Pm em = em^T Pm (s - Lam em) - s^T Pm em
                                          = -1/2 em^T (Lam^T Pm + Pm Lam) em,

    so the ``Pm`` terms of ``Upsilon`` in (41), and of ``Kp`` in (39), carry 1/2
    (``pm_weight = 0.5``). The full ``Lam^T Pm + Pm Lam`` that (39) prints
    (``pm_weight = 1``) follows only with ``V`` containing ``em^T Pm em`` and
    ``tau_a = 2 Pm em``.

    For fixed ``kappa`` the LMI is linear in ``(K, Pm)`` (``Ka = K - (rho^2/4 + 1/(2 kappa^2)) I
    - Psi_s``, ``Kp = Lam^T Ka Lam + Lam^T Pm + Pm Lam - Psi_e``) and is solved with
    ``trace(K) + 1e-3 trace(Pm)`` minimised.

    Choice of ``kappa`` (a criterion over ``K`` and ``Pm`` together): ``kappa`` trades the
    two against each other through (37): a small ``kappa`` raises ``K`` (``1/(2 kappa^2)``
    in ``Ka``), a large one raises ``Pm`` (``kappa^2/2 Psi_J`` in ``Upsilon = Lam^T Pm +
    Pm Lam - Psi_e - kappa^2/2 Psi_J``). The control law (32), (38) applies
    ``K s + Pm em = (K Lam + Pm) em + K em'``, so the gain from the motion error to the
    torque is ``K Lam + Pm``; the ``kappa`` kept is the one with the smallest
    ``||K Lam + Pm||_2``, which sets the peak torque of the transient (an earlier version
    kept the smallest ``trace(K)``, which pushes ``kappa`` to the top of any grid because
    ``K`` only falls as ``1/(2 kappa^2)`` while ``Pm`` grows as ``kappa^2``).

    Parameters
    ----------
    Lam : ndarray, shape (n - m, n - m)
        ``Lam_m``.
    rho : float
        Attenuation parameter of (40) (level ``1/rho``).
    Q : ndarray, shape (2(n - m), 2(n - m))
        Weight of (39).
    Psi_e, Psi_s, Psi_J : ndarray, shape (n - m, n - m)
        The bounds of (37).
    kappas : tuple of float, optional
        Grid of ``kappa`` (default ``2^(k/2)``, ``k = -8 .. 6``: 1/16 .. 8).
    eps : float, optional
        Margin of the strict inequalities.
    pm_weight : float, optional
        Weight of ``Lam^T Pm + Pm Lam`` in ``Kp``: 1 as printed, 0.5 as derived above.

    Returns
    -------
    MotionForceDesign

    Raises
    ------
    DesignError
        If no ``kappa`` of the grid is feasible.
    """
    cp = _cvxpy()
    Lam = np.asarray(Lam, dtype=float)
    m = Lam.shape[0]
    eye = np.eye(m)
    w, v = np.linalg.eigh(0.5 * (Psi_J + Psi_J.T))
    sq = v @ np.diag(np.sqrt(np.clip(w, 0, None))) @ v.T
    best = None
    traces: list[float | None] = []
    scores: list[float | None] = []
    for kappa in kappas:
        K = cp.Variable((m, m), symmetric=True)
        Pm = cp.Variable((m, m), symmetric=True)
        Ka = K - (rho ** 2 / 4 + 1 / (2 * kappa ** 2)) * eye - Psi_s
        Kp = Lam.T @ Ka @ Lam + pm_weight * (Lam.T @ Pm + Pm @ Lam) - Psi_e
        Q11, Q21, Q22 = Q[:m, :m], Q[m:, :m], Q[m:, m:]
        big = cp.bmat([[Kp - Q11, Lam.T @ Ka - Q21.T, kappa * sq / math.sqrt(2)],
                       [Ka @ Lam - Q21, Ka - Q22, np.zeros((m, m))],
                       [(kappa * sq / math.sqrt(2)).T, np.zeros((m, m)), eye]])
        cons = [0.5 * (big + big.T) >> eps * np.eye(3 * m), K >> eps * eye, Pm >> eps * eye]
        prob = cp.Problem(cp.Minimize(cp.trace(K) + 1e-3 * cp.trace(Pm)), cons)
        status = "error"
        for solver in _solver_candidates(None):
            try:
                prob.solve(solver=solver)
                status = prob.status
                break
            except cp.error.SolverError:
                continue
        if status not in _OK_STATUSES or K.value is None:
            traces.append(None)
            scores.append(None)
            continue
        Kv, Pv = 0.5 * (K.value + K.value.T), 0.5 * (Pm.value + Pm.value.T)
        traces.append(float(np.trace(Kv)))
        score = float(np.linalg.norm(Kv @ Lam + Pv, 2))
        scores.append(score)
        if best is None or score < best[0]:
            best = (score, Kv, Pv, kappa)
    if best is None:
        raise DesignError(f"LMI (39) infeasible for every kappa in {kappas} (rho={rho})")
    _, Kv, Pv, kappa = best
    lhs = lmi39_matrix(Kv, Pv, Lam, rho, kappa, Q, Psi_e, Psi_s, Psi_J, pm_weight=pm_weight)
    min_eig = float(np.linalg.eigvalsh(0.5 * (lhs + lhs.T)).min())
    logger.info("LMI (39): kappa=%g, trace K=%g, ||K Lam + Pm|| = %g, min eig %.3g", kappa, np.trace(Kv),
                best[0], min_eig)
    return MotionForceDesign(Kv, Pv, kappa, min_eig, tuple(kappas), tuple(traces), tuple(scores))
