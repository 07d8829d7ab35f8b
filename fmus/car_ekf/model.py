"""CarEKF FMU: the chained-form extended Kalman filter of seed 002 §3.6 (filterpy, or the same
equations written out: ``use_filterpy``)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from fuzzycosim.controllers.car_ekf import CarEKF, ChainedEKF, ekf_step, measurement_into
from fuzzycosim.controllers.jit import kernel
from fuzzycosim.fmus.common.slave import FmuStepError, FuzzySlave, integer_range, positive

__all__ = ["CarEKFSlave", "ekf_outputs", "ekf_slave_step"]


@kernel
def ekf_outputs(x: np.ndarray, P: np.ndarray, pose_hat: np.ndarray, P_diag: np.ndarray, P_out: np.ndarray,
                xi_hat: np.ndarray) -> None:
    """The FMU's outputs from the estimate ``x`` (3,) and covariance ``P`` (3, 3): ``pose_hat = g(x)``
    (3,), ``P_diag`` (3,), ``P_out`` (3, 3) and ``xi_hat`` (3,)."""
    measurement_into(x, pose_hat)
    for i in range(3):
        P_diag[i] = P[i, i]
        xi_hat[i] = x[i]
        for j in range(3):
            P_out[i, j] = P[i, j]


@kernel
def ekf_slave_step(x: np.ndarray, P: np.ndarray, Q: np.ndarray, R: np.ndarray, u: float, w: float, h: float,
                   z: np.ndarray, pose_hat: np.ndarray, P_diag: np.ndarray, P_out: np.ndarray,
                   xi_hat: np.ndarray) -> float:
    """:func:`controllers.car_ekf.ekf_step` and, when it succeeds, :func:`ekf_outputs`; returns its determinant."""
    det = ekf_step(x, P, Q, R, u, w, h, z)
    if det != 0.0 and math.isfinite(det):
        ekf_outputs(x, P, pose_hat, P_diag, P_out, xi_hat)
    return det


class CarEKFSlave(FuzzySlave):
    """Predict with the encoder speeds over each step (T = step size), update with z."""

    uses_kernels = True

    fmu_name = "CarEKF"
    fmu_description = (
        "Extended Kalman filter of seed 002 in chained-form coordinates (filterpy's equations): fuses encoder "
        "speeds, compass and position sensor; outputs the estimated pose and covariance diagonal"
    )
    default_stop = 20.0
    default_step = 1e-4
    EXTRA_REQUIREMENTS = ("filterpy",)  # with use_filterpy = 1

    def declare(self) -> None:
        self.parameter("F0", np.array([0.9, 0.7, 0.7]), "1", "initial covariance diagonal F(0)", check=positive)
        self.parameter("q_noise", 0.1, "1", "process noise Q = q I", check=positive)
        self.parameter("r_noise", 3e-5, "1", "measurement noise R = r I", check=positive)
        self.parameter("pose0", np.array([-3.0, 2.0, 5.68]), "1", "initial estimate")
        self.parameter("use_filterpy", 0, None, "1: filterpy's ExtendedKalmanFilter; 0: the same equations "
                       "written out (equal to rounding, several times faster)", kind="Integer",
                       check=integer_range(0, 1))
        self.input("z", np.array([-3.0, 2.0, 5.68]), "1", "measured x, y (m), phi (rad)")
        self.input("u_meas", 0.0, "m/s", "encoder linear speed")
        self.input("w_meas", 0.0, "rad/s", "encoder angular speed")
        self._zb = np.zeros((1, 3))
        self._zb[0] = self.z
        self.z = self._zb[0]
        self._input_block = self._zb
        self._input_scalars = ("u_meas", "w_meas")
        deps = tuple(self.input_names("z") + ["u_meas", "w_meas"])
        self.output("pose_hat", np.zeros(3), "1", "estimated pose", depends_on=deps)
        self.output("P_diag", np.zeros(3), "1", "diagonal of the covariance (chained form)", depends_on=deps)
        self.output("P", np.zeros((3, 3)), "1", "covariance of the chained-form estimate", depends_on=deps)
        self.output("xi_hat", np.zeros(3), "1", "chained-form estimate xi", depends_on=deps)

    def setup(self) -> None:
        cls = CarEKF if self.use_filterpy else ChainedEKF
        self.ekf = cls(np.array(self.pose0), np.diag(np.array(self.F0)), self.q_noise * np.eye(3),
                          self.r_noise * np.eye(3))
        self._u, self._w = float(self.u_meas), float(self.w_meas)

    def compute_outputs(self) -> None:
        ekf_outputs(np.ascontiguousarray(self.ekf.x.ravel()), np.ascontiguousarray(self.ekf.P), self.pose_hat,
                    self.P_diag, self.P, self.xi_hat)

    def step(self, t: float, h: float) -> None:
        ekf = self.ekf
        if isinstance(ekf, ChainedEKF):
            det = ekf_slave_step(ekf.x, ekf.P, ekf.Q, ekf.R, self._u, self._w, h, self.z, self.pose_hat,
                                 self.P_diag, self.P, self.xi_hat)
            if not (det != 0.0 and math.isfinite(det)):
                raise FmuStepError(f"EKF update failed: innovation covariance is singular (det = {det})")
            self._u, self._w = self.u_meas, self.w_meas
            return
        try:
            ekf.step(self._u, self._w, h, np.array(self.z))
        except (np.linalg.LinAlgError, ValueError) as exc:
            raise FmuStepError(f"EKF update failed: {exc}") from exc
        self._u, self._w = float(self.u_meas), float(self.w_meas)
        self.compute_outputs()

    def internal_state(self) -> dict[str, Any]:
        return {"ekf": self.ekf.get_state(), "uw": np.array([self._u, self._w])}

    def set_internal_state(self, state: dict[str, Any]) -> None:
        self.setup()
        self.ekf.set_state(state["ekf"])
        self._u, self._w = (float(v) for v in state["uw"])
