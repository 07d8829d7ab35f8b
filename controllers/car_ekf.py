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
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["CarEKF", "ChainedEKF", "to_chained", "from_chained", "measurement", "measurement_jacobian", "transition"]


def to_chained(q: np.ndarray) -> np.ndarray:
    """``xi = R(phi) q`` (3,)."""
    x, y, phi = q
    c, s = math.cos(phi), math.sin(phi)
    return np.array([-phi, x * c + y * s, -x * s + y * c])


def from_chained(xi: np.ndarray) -> np.ndarray:
    """``q = R^-1 xi`` (3,)."""
    return measurement(xi)


def measurement(xi: np.ndarray) -> np.ndarray:
    """``g(xi) = (xi2 cos xi1 + xi3 sin xi1, -xi2 sin xi1 + xi3 cos xi1, -xi1)``."""
    c, s = math.cos(xi[0]), math.sin(xi[0])
    return np.array([xi[1] * c + xi[2] * s, -xi[1] * s + xi[2] * c, -xi[0]])


def measurement_jacobian(xi: np.ndarray) -> np.ndarray:
    """``H = dg/dxi`` (3, 3) of seed 002 (21)."""
    c, s = math.cos(xi[0]), math.sin(xi[0])
    return np.array([[-(xi[1] * s - xi[2] * c), c, s], [-(xi[1] * c + xi[2] * s), -s, c], [-1.0, 0.0, 0.0]])


def transition(u: float, w: float, T: float) -> tuple[np.ndarray, np.ndarray]:
    """``A`` (3, 3) and ``chi`` (3,) of the exact discretisation over ``T``."""
    wt = w * T
    c, s = math.cos(wt), math.sin(wt)
    A = np.array([[1.0, 0.0, 0.0], [0.0, c, s], [0.0, -s, c]])
    if abs(w) > 1e-9:
        chi = np.array([-wt, u * s / w, u * (c - 1.0) / w])
    else:
        chi = np.array([-wt, u * T, -0.5 * u * w * T * T])
    return A, chi


def _residual(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    d[2] = (d[2] + math.pi) % (2 * math.pi) - math.pi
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
    """Inverse of a 3x3 matrix by cofactors (``np.linalg.inv``'s LAPACK call costs more
    than the whole filter step at this size)."""
    (a, b, c), (d, e, f), (g, h, i) = S.tolist()
    A, B, C = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * A + b * B + c * C
    if not (det != 0.0 and math.isfinite(det)):
        raise np.linalg.LinAlgError(f"innovation covariance is singular (det = {det})")
    r = 1.0 / det
    return np.array([[A * r, (c * h - b * i) * r, (b * f - c * e) * r],
                     [B * r, (a * i - c * g) * r, (c * d - a * f) * r],
                     [C * r, (b * g - a * h) * r, (a * e - b * d) * r]])


class ChainedEKF:
    """:class:`CarEKF` without filterpy's per-call overhead (same interface and equations)."""

    def __init__(self, q0: np.ndarray, F0: np.ndarray, Q: np.ndarray, R: np.ndarray) -> None:
        self.x = to_chained(np.asarray(q0, dtype=float))
        self.P = np.array(F0, dtype=float)
        self.Q = np.array(Q, dtype=float)
        self.R = np.array(R, dtype=float)
        self._I = np.eye(3)

    def step(self, u: float, w: float, T: float, z: np.ndarray) -> np.ndarray:
        """Predict over ``T`` with encoder speeds ``u, w``, update with ``z = (x, y, phi)``; return q_hat."""
        A, chi = transition(u, w, T)
        x = A @ self.x + chi
        P = A @ self.P @ A.T + self.Q
        H = measurement_jacobian(x)
        PHT = P @ H.T
        K = PHT @ _inv3(H @ PHT + self.R)
        y = _residual(z, measurement(x))
        self.x = x + K @ y
        I_KH = self._I - K @ H
        self.P = I_KH @ P @ I_KH.T + K @ self.R @ K.T
        return self.pose()

    def pose(self) -> np.ndarray:
        return from_chained(self.x)

    def get_state(self) -> dict[str, np.ndarray]:
        return {"x": self.x.reshape(3, 1).copy(), "P": self.P.copy()}

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        self.x = np.array(state["x"], dtype=float).ravel()
        self.P = np.array(state["P"], dtype=float)
