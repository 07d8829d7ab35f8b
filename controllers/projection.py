"""Projection operators for the adaptive update laws.

* :func:`smooth_projection`: the smooth projection of Pomet & Praly (1992) used in
  update law (10) of seed 000 (and (33) of seed 000, (25)-(26) of seed 001).  It
  keeps ``tr(Theta^T Theta) <= theta_bar`` along continuous-time solutions.
* :func:`clip_to_ball`: a radial discrete-time safeguard after an explicit Euler step.
* :func:`project_min_eigenvalue`: Frobenius projection onto
  ``{S = S^T, lambda_min(S) >= lam_min}``; used for the G-estimate of seed 001.
* :func:`projected_euler_step`: one explicit Euler step of ``theta' = Proj(rate)``
  followed by :func:`clip_to_ball`.

For arrays of any shape the Frobenius inner product is used:
``tr(Theta^T Theta) = sum(theta**2)`` and ``<theta, rate> = sum(theta * rate)``.

The arithmetic is in compiled kernels on flat vectors (:func:`smooth_projection_flat`,
:func:`clip_to_ball_flat`, :func:`projected_euler_flat`, :func:`project_min_eigenvalue_sym`;
see :mod:`controllers.jit`); the functions above check their arguments and call them.
"""

from __future__ import annotations

import math

import numpy as np

from .errors import ParameterError
from .jit import kernel
from .linalg import pairwise_sum

__all__ = [
    "clip_to_ball",
    "clip_to_ball_flat",
    "project_min_eigenvalue",
    "project_min_eigenvalue_sym",
    "projected_euler_flat",
    "projected_euler_step",
    "smooth_projection",
    "smooth_projection_flat",
]


@kernel
def smooth_projection_flat(theta: np.ndarray, rate: np.ndarray, theta_bar: float, eps: float) -> np.ndarray:
    """Kernel of :func:`smooth_projection` on flat vectors ``theta``, ``rate`` (n,); new array (n,)."""
    n = theta.shape[0]
    tmp = np.empty(n)
    for i in range(n):
        tmp[i] = theta[i] * theta[i]
    nsq = pairwise_sum(tmp)
    c = (nsq - theta_bar + eps) / eps
    for i in range(n):
        tmp[i] = theta[i] * rate[i]
    inner = pairwise_sum(tmp)
    out = np.empty(n)
    if c >= 0.0 and inner > 0.0:
        k = c * (inner / nsq)
        for i in range(n):
            out[i] = rate[i] - k * theta[i]
    else:
        for i in range(n):
            out[i] = rate[i]
    return out


@kernel
def clip_to_ball_flat(theta: np.ndarray, theta_bar: float) -> np.ndarray:
    """Kernel of :func:`clip_to_ball` on a flat vector ``theta`` (n,); new array (n,)."""
    n = theta.shape[0]
    out = np.empty(n)
    for i in range(n):
        out[i] = theta[i] * theta[i]
    nsq = pairwise_sum(out)
    if nsq <= theta_bar:
        for i in range(n):
            out[i] = theta[i]
        return out
    factor = math.sqrt(theta_bar / nsq)
    tmp = np.empty(n)
    while True:
        for i in range(n):
            out[i] = theta[i] * factor
            tmp[i] = out[i] * out[i]
        if pairwise_sum(tmp) <= theta_bar:
            return out
        factor = np.nextafter(factor, 0.0) * (1.0 - 2.0**-52)


@kernel
def projected_euler_flat(theta: np.ndarray, rate: np.ndarray, h: float, theta_bar: float,
                         eps: float) -> np.ndarray:
    """Kernel of :func:`projected_euler_step` on flat vectors (n,); new array (n,)."""
    p = smooth_projection_flat(theta, rate, theta_bar, eps)
    n = theta.shape[0]
    step = np.empty(n)
    for i in range(n):
        step[i] = theta[i] + h * p[i]
    return clip_to_ball_flat(step, theta_bar)


@kernel
def project_min_eigenvalue_sym(sym: np.ndarray, lam_min: float) -> np.ndarray:
    """Kernel of :func:`project_min_eigenvalue` for a symmetric ``sym`` (m, m); new array (m, m)."""
    w, v = np.linalg.eigh(sym)
    if w.min() >= lam_min:
        return sym.copy()
    m = sym.shape[0]
    out = np.zeros((m, m))
    for i in range(m):
        for j in range(m):
            acc = 0.0
            for k in range(m):
                acc += v[i, k] * max(w[k], lam_min) * v[j, k]
            out[i, j] = acc
    res = np.empty((m, m))
    for i in range(m):
        for j in range(m):
            res[i, j] = 0.5 * (out[i, j] + out[j, i])
    return res


def _check_ball(theta_bar: float, eps: float) -> None:
    if not (math.isfinite(theta_bar) and math.isfinite(eps)):
        raise ParameterError(f"theta_bar={theta_bar} and eps={eps} must be finite")
    if not eps > 0:
        raise ParameterError(f"eps must be > 0, got {eps}")
    if not theta_bar > eps:
        raise ParameterError(f"theta_bar must be > eps, got theta_bar={theta_bar}, eps={eps}")


def smooth_projection(
    theta: np.ndarray, rate: np.ndarray, theta_bar: float, eps: float
) -> np.ndarray:
    """Smooth projection of an update rate (Pomet & Praly; update law (10) of seed 000).

    With ``c(Theta) = (tr(Theta^T Theta) - theta_bar + eps) / eps``::

        Proj(rate) = rate - c * (<Theta, rate> / tr(Theta^T Theta)) * Theta
                         if c >= 0 and <Theta, rate> > 0,
        Proj(rate) = rate  otherwise.

    Along ``Theta' = Proj(rate)``: ``d/dt tr(Theta^T Theta) = 2 <Theta, rate> (1 - c)``
    in the active case, which is <= 0 once ``tr(Theta^T Theta) >= theta_bar``
    (``c >= 1``); hence ``tr(Theta^T Theta) <= theta_bar`` for all t if
    ``c(Theta(0)) < 0``.  Within the boundary layer ``0 <= c <= 1`` the correction is
    phased in continuously, so ``Proj`` is locally Lipschitz.  Also
    ``-<Theta~, Proj(rate) - rate> <= 0`` for any ``Theta*`` inside the inner ball, so
    the Lyapunov argument of the unprojected law is preserved.

    Parameters
    ----------
    theta : ndarray, any shape
        Current parameters ``Theta``.
    rate : ndarray, same shape as ``theta``
        Unprojected rate (e.g. ``gamma * Y_d^T s chi^T``).
    theta_bar : float
        Bound on ``tr(Theta^T Theta)``; must exceed ``eps``.
    eps : float
        Width of the boundary layer, > 0.

    Returns
    -------
    ndarray, same shape as ``theta``
        Projected rate.
    """
    _check_ball(theta_bar, eps)
    th = np.asarray(theta, dtype=float)
    rt = np.asarray(rate, dtype=float)
    if th.shape != rt.shape:
        raise ParameterError(f"rate shape {rt.shape} differs from theta shape {th.shape}")
    # in the active case nsq >= theta_bar - eps > 0, so the kernel's division is safe
    flat = smooth_projection_flat(np.ascontiguousarray(th).reshape(-1), np.ascontiguousarray(rt).reshape(-1),
                                  float(theta_bar), float(eps))
    return flat.reshape(th.shape)


def clip_to_ball(theta: np.ndarray, theta_bar: float) -> np.ndarray:
    """Scale ``theta`` radially onto the ball ``sum(theta**2) <= theta_bar`` if outside.

    Discrete-time safeguard: the continuous-time smooth projection guarantees the bound
    exactly, but an explicit Euler step of length ``h`` follows the tangent and can
    overshoot the ball by ``O(h^2)`` (or by much more for very large rates).  The
    radial scaling is the Euclidean projection onto the ball.  The returned array
    satisfies ``sum(out**2) <= theta_bar`` in floating point.

    Parameters
    ----------
    theta : ndarray, any shape
    theta_bar : float
        Ball radius squared, > 0.

    Returns
    -------
    ndarray, same shape as ``theta`` (a new array)
    """
    if not (math.isfinite(theta_bar) and theta_bar > 0):
        raise ParameterError(f"theta_bar must be finite and > 0, got {theta_bar}")
    th = np.ascontiguousarray(theta, dtype=float)
    return clip_to_ball_flat(th.reshape(-1), float(theta_bar)).reshape(th.shape)


def project_min_eigenvalue(S: np.ndarray, lam_min: float) -> np.ndarray:
    """Frobenius projection onto ``{S = S^T, S >= lam_min I}``.

    The matrix is symmetrised, ``S_s = (S + S^T)/2``, eigen-decomposed
    ``S_s = V diag(w) V^T`` and the eigenvalues clipped: ``V diag(max(w, lam_min)) V^T``.
    If all eigenvalues already satisfy the bound, ``S_s`` is returned unchanged (no
    round-off from re-assembly).  Used for the lambda_min-projection of the G-estimate
    in seed 001 (25)-(26), reconstructed.

    Parameters
    ----------
    S : ndarray, shape (m, m)
    lam_min : float
        Lower eigenvalue bound.

    Returns
    -------
    ndarray, shape (m, m)
        Symmetric, with eigenvalues >= lam_min (up to rounding of the order of
        ``1e-16 * max|w|``).
    """
    a = np.asarray(S, dtype=float)
    if a.ndim != 2 or a.shape[0] != a.shape[1]:
        raise ParameterError(f"S must be a square matrix, got shape {a.shape}")
    if not math.isfinite(lam_min):
        raise ParameterError(f"lam_min must be finite, got {lam_min}")
    sym = np.ascontiguousarray(0.5 * (a + a.T))
    return project_min_eigenvalue_sym(sym, float(lam_min))


def projected_euler_step(
    theta: np.ndarray, rate: np.ndarray, h: float, theta_bar: float, eps: float
) -> np.ndarray:
    """One explicit Euler step of ``Theta' = Proj(rate)``, then :func:`clip_to_ball`.

    ``Theta_new = clip_to_ball(Theta + h * smooth_projection(Theta, rate), theta_bar)``
    (update law (10) of seed 000, discretised with a zero-order hold on ``rate``).

    Parameters
    ----------
    theta : ndarray, any shape
    rate : ndarray, same shape as ``theta``
    h : float
        Step length, >= 0.
    theta_bar, eps : float
        Projection parameters, ``theta_bar > eps > 0``.

    Returns
    -------
    ndarray, same shape as ``theta``
        New parameters with ``sum(out**2) <= theta_bar``.
    """
    if not (math.isfinite(h) and h >= 0):
        raise ParameterError(f"step h must be finite and >= 0, got {h}")
    _check_ball(theta_bar, eps)
    th = np.ascontiguousarray(theta, dtype=float)
    rt = np.ascontiguousarray(rate, dtype=float)
    if th.shape != rt.shape:
        raise ParameterError(f"rate shape {rt.shape} differs from theta shape {th.shape}")
    out = projected_euler_flat(th.reshape(-1), rt.reshape(-1), float(h), float(theta_bar), float(eps))
    return out.reshape(th.shape)
