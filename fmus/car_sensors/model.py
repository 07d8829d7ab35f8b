"""CarSensors FMU: encoders, vector compass and position sensor of seed 002, plus dead reckoning."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from fuzzycosim.fmus.common.slave import FuzzySlave, integer_range, nonnegative, positive

__all__ = ["CarSensorsSlave"]


class CarSensorsSlave(FuzzySlave):
    """Noisy measurements of the car (Gaussian, seeded) and the dead-reckoned pose."""

    fmu_name = "CarSensors"
    fmu_description = (
        "Sensors of the seed 002 car: incremental encoders (wheel speeds), vector compass (phi), "
        "position sensor (x, y), all with seeded Gaussian noise; encoder dead reckoning"
    )
    default_stop = 20.0
    default_step = 1e-4

    def declare(self) -> None:
        self.parameter("r", 0.15, "m", "wheel radius (for dead reckoning)", check=positive)
        self.parameter("b", 0.75, "m", "half axle length (for dead reckoning)", check=positive)
        self.parameter("encoder_std", 0.05, "rad/s", "encoder noise std (GUESS)", check=nonnegative)
        self.parameter("compass_std", math.sqrt(3e-5), "rad", "compass noise std (sqrt R)", check=nonnegative)
        self.parameter("position_std", math.sqrt(3e-5), "m", "position noise std (sqrt R)", check=nonnegative)
        self.parameter("seed", 1, None, "noise seed", kind="Integer", check=integer_range(0, 2**31 - 1))
        self.parameter("pose0", np.array([-3.0, 2.0, 5.68]), "1", "initial pose of the dead reckoning")
        self.input("pose", np.array([-3.0, 2.0, 5.68]), "1", "true pose x (m), y (m), phi (rad)")
        self.input("eta", np.zeros(2), "rad/s", "true wheel speeds")
        deps = tuple(self.input_names("pose") + self.input_names("eta"))
        self.output("eta_meas", np.zeros(2), "rad/s", "measured wheel speeds", depends_on=deps)
        self.output("u_meas", 0.0, "m/s", "linear speed from the encoders", depends_on=deps)
        self.output("w_meas", 0.0, "rad/s", "angular speed from the encoders", depends_on=deps)
        self.output("z", np.zeros(3), "1", "position sensor x, y (m) and compass phi (rad)", depends_on=deps)
        self.output("dr_pose", np.zeros(3), "1", "dead-reckoned pose from the encoders", depends_on=deps)

    def setup(self) -> None:
        self.rng = np.random.default_rng(int(self.seed))
        self.dr = np.array(self.pose0, dtype=float)

    def _measure(self) -> None:
        n = self.rng.standard_normal(5)
        self.eta_meas[:] = np.array(self.eta) + self.encoder_std * n[:2]
        self.u_meas = 0.5 * self.r * (self.eta_meas[0] + self.eta_meas[1])
        self.w_meas = self.r / (2 * self.b) * (self.eta_meas[0] - self.eta_meas[1])
        self.z[:] = np.array(self.pose) + np.array([self.position_std * n[2], self.position_std * n[3],
                                                     self.compass_std * n[4]])
        self.dr_pose[:] = self.dr

    def compute_outputs(self) -> None:
        self._measure()

    def step(self, t: float, h: float) -> None:
        # dead reckoning over the step with the speeds measured at its start
        u, w = self.u_meas, self.w_meas
        self.dr = self.dr + h * np.array([u * math.cos(self.dr[2]), u * math.sin(self.dr[2]), w])
        self._measure()

    def internal_state(self) -> dict[str, Any]:
        return {"rng": self.rng.bit_generator.state, "dr": self.dr}

    def set_internal_state(self, state: dict[str, Any]) -> None:
        self.rng = np.random.default_rng()
        self.rng.bit_generator.state = state["rng"]
        self.dr = np.array(state["dr"], dtype=float)
