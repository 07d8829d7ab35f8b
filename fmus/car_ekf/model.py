"""CarEKF FMU: the chained-form extended Kalman filter of seed 002 §3.6 (filterpy, or the same
equations written out: ``use_filterpy``)."""

from __future__ import annotations

from typing import Any

import numpy as np

from fuzzycosim.controllers.car_ekf import CarEKF, ChainedEKF
from fuzzycosim.fmus.common.slave import FmuStepError, FuzzySlave, integer_range, positive

__all__ = ["CarEKFSlave"]


class CarEKFSlave(FuzzySlave):
    """Predict with the encoder speeds over each step (T = step size), update with z."""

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
        self.pose_hat[:] = self.ekf.pose()
        P = self.ekf.P
        self.P_diag[:] = np.diag(P)
        self.P[:] = P
        self.xi_hat[:] = self.ekf.x.ravel()

    def step(self, t: float, h: float) -> None:
        try:
            self.ekf.step(self._u, self._w, h, np.array(self.z))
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
