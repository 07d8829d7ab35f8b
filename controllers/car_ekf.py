"""EKF of seed 002 §3.6 in the chained-form coordinates, on filterpy.

``xi = [-phi, x cos phi + y sin phi, -x sin phi + y cos phi]``; model
``xi(k+1) = A(w T) xi + chi`` with ``A = [[1, 0, 0], [0, cos wT, sin wT], [0, -sin wT, cos wT]]``
and ``chi = [-w T, u sin(wT)/w, u (cos wT - 1)/w]`` (``w -> 0`` limit ``[0, u T, 0]``), u and
w from the encoders; measurement ``z = (x, y, phi) = g(xi)`` with the Jacobian H of §3.6.
Prediction ``xi = A xi + chi``, ``F = A P A^T + Q``; update with gain ``K = F H^T (H F H^T + R)^-1``
(filterpy's ``ExtendedKalmanFilter``; the angle residual is wrapped to (-pi, pi]).

:class:`ChainedEKF` is the same filter written out on 3x3 arrays (same equations,
Joseph-form covariance update as filterpy; equal to rounding, tested): filterpy's
``update`` deep-copies the measurement and inverts through ``scipy.linalg`` on every
call, about 75 microseconds per step, which at the paper's 10 kHz rate cost more
than the whole rest of the car loop. The CarEKF FMU uses it unless told otherwise.

Every equation is a compiled kernel (:mod:`controllers.jit`): the chained coordinates
(:func:`to_chained_into`), the measurement and its Jacobian (:func:`measurement_into`,
:func:`measurement_jacobian_into`), the exact discretisation (:func:`transition_into`),
the angle wrap of the residual (:func:`wrap_angle`) and the whole filter step
(:func:`ekf_step`); the array-returning functions below and filterpy's callbacks call
them.
"""

from __future__ import annotations

import math

import numpy as np

from .jit import kernel

__all__ = ["CarEKF", "ChainedEKF", "ekf_step", "from_chained", "measurement", "measurement_into",
           "measurement_jacobian", "measurement_jacobian_into", "to_chained", "to_chained_into", "transition",
           "transition_into", "wrap_angle"]


@kernel
def to_chained_into(q: np.ndarray, out: np.ndarray) -> None:
    """``xi = [-phi, x cos phi + y sin phi, -x sin phi + y cos phi]`` of ``q = (x, y, phi)``, shapes (3,)."""
    x, y, phi = q[0], q[1], q[2]
    c, s = math.cos(phi), math.sin(phi)
    out[0] = -phi
    out[1] = x * c + y * s
    out[2] = -x * s + y * c


@kernel
def measurement_into(xi: np.ndarray, out: np.ndarray) -> None:
    """``g(xi) = (xi2 cos xi1 + xi3 sin xi1, -xi2 sin xi1 + xi3 cos xi1, -xi1)``, shapes (3,)."""
    c, s = math.cos(xi[0]), math.sin(xi[0])
    a, b = xi[1], xi[2]
    out[0] = a * c + b * s
    out[1] = -a * s + b * c
    out[2] = -xi[0]


@kernel
def measurement_jacobian_into(xi: np.ndarray, H: np.ndarray) -> None:
    """``H = dg/dxi`` (3, 3) of seed 002 (21) at ``xi`` (3,)."""
    c, s = math.cos(xi[0]), math.sin(xi[0])
    H[0, 0] = -(xi[1] * s - xi[2] * c)
    H[0, 1] = c
    H[0, 2] = s
    H[1, 0] = -(xi[1] * c + xi[2] * s)
    H[1, 1] = -s
    H[1, 2] = c
    H[2, 0] = -1.0
    H[2, 1] = 0.0
    H[2, 2] = 0.0


@kernel
def transition_into(u: float, w: float, T: float, A: np.ndarray, chi: np.ndarray) -> None:
    """``A`` (3, 3) and ``chi`` (3,) of the exact discretisation over ``T`` (module docstring)."""
    wt = w * T
    c, s = math.cos(wt), math.sin(wt)
    A[0, 0], A[0, 1], A[0, 2] = 1.0, 0.0, 0.0
    A[1, 0], A[1, 1], A[1, 2] = 0.0, c, s
    A[2, 0], A[2, 1], A[2, 2] = 0.0, -s, c
    chi[0] = -wt
    if abs(w) > 1e-9:
        chi[1] = u * s / w
        chi[2] = u * (c - 1.0) / w
    else:
        chi[1] = u * T
        chi[2] = -0.5 * u * w * T * T


@kernel
def wrap_angle(d: float) -> float:
    """``d`` wrapped to ``[-pi, pi)``: ``(d + pi) mod 2 pi - pi``."""
    return (d + math.pi) % (2 * math.pi) - math.pi


@kernel
def inv3_into(S: np.ndarray, out: np.ndarray) -> float:
    """Inverse of a 3x3 matrix by cofactors into ``out`` (3, 3); returns the determinant.

    ``out`` is written only when the determinant is finite and non-zero.
    """
    a, b, c = S[0, 0], S[0, 1], S[0, 2]
    d, e, f = S[1, 0], S[1, 1], S[1, 2]
    g, h, i = S[2, 0], S[2, 1], S[2, 2]
    A, B, C = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * A + b * B + c * C
    if not (det != 0.0 and math.isfinite(det)):
        return det
    r = 1.0 / det
    out[0, 0], out[0, 1], out[0, 2] = A * r, (c * h - b * i) * r, (b * f - c * e) * r
    out[1, 0], out[1, 1], out[1, 2] = B * r, (a * i - c * g) * r, (c * d - a * f) * r
    out[2, 0], out[2, 1], out[2, 2] = C * r, (b * g - a * h) * r, (a * e - b * d) * r
    return det


@kernel
def _mm3(A: np.ndarray, B: np.ndarray, bt: bool, out: np.ndarray) -> None:
    """``out = A B`` (``A B^T`` when ``bt``), all (3, 3); ``out`` may not be ``A`` or ``B``."""
    for i in range(3):
        for j in range(3):
            acc = 0.0
            for k in range(3):
                acc += A[i, k] * (B[j, k] if bt else B[k, j])
            out[i, j] = acc


@kernel
def ekf_step(x: np.ndarray, P: np.ndarray, Q: np.ndarray, R: np.ndarray, u: float, w: float, T: float,
             z: np.ndarray) -> float:
    """One predict-update cycle of the chained-form EKF, in place (module docstring).

    Prediction ``x = A x + chi``, ``F = A P A^T + Q``; update with
    ``K = F H^T (H F H^T + R)^-1``, the residual ``z - g(x)`` with its angle wrapped, and
    the Joseph form ``P = (I - K H) F (I - K H)^T + K R K^T``.

    Parameters
    ----------
    x : ndarray, shape (3,)
        Chained-form estimate; replaced by the updated one.
    P : ndarray, shape (3, 3)
        Covariance; replaced by the updated one.
    Q, R : ndarray, shape (3, 3)
        Process and measurement noise covariances.
    u, w : float
        Encoder linear (m/s) and angular (rad/s) speeds over the step.
    T : float
        Step length, s.
    z : ndarray, shape (3,)
        Measured ``x, y, phi``.

    Returns
    -------
    float
        The determinant of the innovation covariance; when it is zero or not finite,
        ``x`` and ``P`` are left unchanged.
    """
    A, chi = np.empty((3, 3)), np.empty(3)
    transition_into(u, w, T, A, chi)
    xp = np.empty(3)
    for i in range(3):
        xp[i] = A[i, 0] * x[0] + A[i, 1] * x[1] + A[i, 2] * x[2] + chi[i]
    AP, F = np.empty((3, 3)), np.empty((3, 3))
    _mm3(A, P, False, AP)
    _mm3(AP, A, True, F)
    for i in range(3):
        for j in range(3):
            F[i, j] += Q[i, j]
    H = np.empty((3, 3))
    measurement_jacobian_into(xp, H)
    PHT, S = np.empty((3, 3)), np.empty((3, 3))
    _mm3(F, H, True, PHT)
    _mm3(H, PHT, False, S)
    for i in range(3):
        for j in range(3):
            S[i, j] += R[i, j]
    Si = np.empty((3, 3))
    det = inv3_into(S, Si)
    if not (det != 0.0 and math.isfinite(det)):
        return det
    K = np.empty((3, 3))
    _mm3(PHT, Si, False, K)
    g = np.empty(3)
    measurement_into(xp, g)
    y0, y1, y2 = z[0] - g[0], z[1] - g[1], wrap_angle(z[2] - g[2])
    KH = np.empty((3, 3))
    _mm3(K, H, False, KH)
    for i in range(3):
        for j in range(3):
            KH[i, j] = (1.0 if i == j else 0.0) - KH[i, j]
    IF, P1, KR, P2 = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    _mm3(KH, F, False, IF)
    _mm3(IF, KH, True, P1)
    _mm3(K, R, False, KR)
    _mm3(KR, K, True, P2)
    for i in range(3):
        x[i] = xp[i] + (K[i, 0] * y0 + K[i, 1] * y1 + K[i, 2] * y2)
        for j in range(3):
            P[i, j] = P1[i, j] + P2[i, j]
    return det


def to_chained(q: np.ndarray) -> np.ndarray:
    """``xi = R(phi) q`` (3,) (:func:`to_chained_into`)."""
    out = np.empty(3)
    to_chained_into(np.ascontiguousarray(q, dtype=float), out)
    return out


def from_chained(xi: np.ndarray) -> np.ndarray:
    """``q = R^-1 xi`` (3,)."""
    return measurement(xi)


def measurement(xi: np.ndarray) -> np.ndarray:
    """``g(xi)`` (3,) (:func:`measurement_into`)."""
    out = np.empty(3)
    measurement_into(np.ascontiguousarray(xi, dtype=float), out)
    return out


def measurement_jacobian(xi: np.ndarray) -> np.ndarray:
    """``H = dg/dxi`` (3, 3) of seed 002 (21) (:func:`measurement_jacobian_into`)."""
    H = np.empty((3, 3))
    measurement_jacobian_into(np.ascontiguousarray(xi, dtype=float), H)
    return H


def transition(u: float, w: float, T: float) -> tuple[np.ndarray, np.ndarray]:
    """``A`` (3, 3) and ``chi`` (3,) of the exact discretisation over ``T`` (:func:`transition_into`)."""
    A, chi = np.empty((3, 3)), np.empty(3)
    transition_into(float(u), float(w), float(T), A, chi)
    return A, chi


def _residual(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    d[2] = wrap_angle(float(d[2]))
    return d


class CarEKF:
    """The EKF of seed 002 on filterpy (see the module docstring)."""

    def __init__(self, q0: np.ndarray, F0: np.ndarray, Q: np.ndarray, R: np.ndarray) -> None:
        from filterpy.kalman import ExtendedKalmanFilter  # imported on use: importing it costs 1.5 s

        self.kf = ExtendedKalmanFilter(dim_x=3, dim_z=3)
        self.kf.x = to_chained(np.asarray(q0, dtype=float)).reshape(3, 1)
        self.kf.P = np.array(F0, dtype=float)
        self.kf.Q = np.array(Q, dtype=float)
        self.kf.R = np.array(R, dtype=float)
        self.kf.B = np.eye(3)

    def step(self, u: float, w: float, T: float, z: np.ndarray) -> np.ndarray:
        """Predict over ``T`` with encoder speeds ``u, w``, update with ``z = (x, y, phi)``; return q_hat."""
        A, chi = transition(u, w, T)
        self.kf.F = A
        self.kf.predict(u=chi.reshape(3, 1))
        self.kf.update(np.asarray(z, dtype=float).reshape(3, 1),
                       HJacobian=lambda x: measurement_jacobian(x.ravel()),
                       Hx=lambda x: measurement(x.ravel()).reshape(3, 1),
                       residual=lambda a, b: _residual(a.ravel(), b.ravel()).reshape(3, 1))
        return self.pose()

    def pose(self) -> np.ndarray:
        return from_chained(self.kf.x.ravel())

    @property
    def x(self) -> np.ndarray:
        """Chained-form estimate (3,)."""
        return self.kf.x.ravel()

    @property
    def P(self) -> np.ndarray:
        """Covariance (3, 3)."""
        return self.kf.P

    def get_state(self) -> dict[str, np.ndarray]:
        return {"x": self.kf.x.copy(), "P": self.kf.P.copy()}

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        self.kf.x = np.array(state["x"], dtype=float).reshape(3, 1)
        self.kf.P = np.array(state["P"], dtype=float)


def _inv3(S: np.ndarray) -> np.ndarray:
    """Inverse of a 3x3 matrix (:func:`inv3_into`; ``np.linalg.inv``'s LAPACK call costs more
    than the whole filter step at this size)."""
    out = np.empty((3, 3))
    det = inv3_into(np.ascontiguousarray(S, dtype=float), out)
    if not (det != 0.0 and math.isfinite(det)):
        raise np.linalg.LinAlgError(f"innovation covariance is singular (det = {det})")
    return out


class ChainedEKF:
    """:class:`CarEKF` without filterpy's per-call overhead: :func:`ekf_step` (same interface and equations)."""

    def __init__(self, q0: np.ndarray, F0: np.ndarray, Q: np.ndarray, R: np.ndarray) -> None:
        self.x = to_chained(np.asarray(q0, dtype=float))
        self.P = np.array(F0, dtype=float)
        self.Q = np.array(Q, dtype=float)
        self.R = np.array(R, dtype=float)

    def step(self, u: float, w: float, T: float, z: np.ndarray) -> np.ndarray:
        """Predict over ``T`` with encoder speeds ``u, w``, update with ``z = (x, y, phi)``; return q_hat.

        Raises
        ------
        numpy.linalg.LinAlgError
            The innovation covariance is singular (the estimate is left unchanged).
        """
        det = ekf_step(self.x, self.P, self.Q, self.R, float(u), float(w), float(T),
                       np.ascontiguousarray(z, dtype=float))
        if not (det != 0.0 and math.isfinite(det)):
            raise np.linalg.LinAlgError(f"innovation covariance is singular (det = {det})")
        return self.pose()

    def pose(self) -> np.ndarray:
        return from_chained(self.x)

    def get_state(self) -> dict[str, np.ndarray]:
        return {"x": self.x.reshape(3, 1).copy(), "P": self.P.copy()}

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        self.x = np.array(state["x"], dtype=float).ravel()
        self.P = np.array(state["P"], dtype=float)
