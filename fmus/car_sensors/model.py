"""CarSensors FMU: encoders, vector compass and position sensor of seed 002, plus dead reckoning.

The inputs ``pose, eta`` are slices of one (1, 5) array; the measurement and the dead
reckoning are the compiled kernels :func:`measure` and :func:`dead_reckon` (the noise
comes from numpy's generator, so the stream is the same with or without them).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from fuzzycosim.controllers.jit import kernel
from fuzzycosim.fmus.common.slave import FuzzySlave, integer_range, nonnegative, positive

__all__ = ["CarSensorsSlave", "dead_reckon", "measure"]


@kernel
def measure(W: np.ndarray, n: np.ndarray, prm: np.ndarray, eta_meas: np.ndarray, z: np.ndarray
            ) -> tuple[float, float]:
    """Noisy measurements of the car.

    Parameters
    ----------
    W : ndarray, shape (1, 5)
        True pose ``x, y, phi`` and wheel speeds ``wr, wl``.
    n : ndarray, shape (5,)
        Standard normal samples.
    prm : ndarray, shape (5,)
        ``[r, b, encoder_std, position_std, compass_std]``.
    eta_meas : ndarray, shape (2,)
        Output: ``eta + encoder_std n[:2]``.
    z : ndarray, shape (3,)
        Output: ``pose + (position_std n2, position_std n3, compass_std n4)``.

    Returns
    -------
    u, w : float
        Linear speed ``r (wr + wl) / 2`` and angular speed ``r (wr - wl) / (2 b)`` from the encoders.
    """
    r, b, enc, pos, comp = prm[0], prm[1], prm[2], prm[3], prm[4]
    eta_meas[0] = W[0, 3] + enc * n[0]
    eta_meas[1] = W[0, 4] + enc * n[1]
    z[0] = W[0, 0] + pos * n[2]
    z[1] = W[0, 1] + pos * n[3]
    z[2] = W[0, 2] + comp * n[4]
    return 0.5 * r * (eta_meas[0] + eta_meas[1]), r / (2 * b) * (eta_meas[0] - eta_meas[1])


@kernel
def dead_reckon(dr: np.ndarray, u: float, w: float, h: float, dr_pose: np.ndarray) -> None:
    """Euler step of the unicycle ``(u cos phi, u sin phi, w)`` on ``dr`` (3,), in place; ``dr_pose = dr``."""
    c, s = math.cos(dr[2]), math.sin(dr[2])
    dr[0] = dr[0] + h * (u * c)
    dr[1] = dr[1] + h * (u * s)
    dr[2] = dr[2] + h * w
    for i in range(3):
        dr_pose[i] = dr[i]


class CarSensorsSlave(FuzzySlave):
    """Noisy measurements of the car (Gaussian, seeded) and the dead-reckoned pose."""

    uses_kernels = True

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
        self._w = np.zeros((1, 5))
        for name, view in (("pose", self._w[0, :3]), ("eta", self._w[0, 3:])):
            view[:] = getattr(self, name)
            setattr(self, name, view)
        self._input_block = self._w
        deps = tuple(self.input_names("pose") + self.input_names("eta"))
        self.output("eta_meas", np.zeros(2), "rad/s", "measured wheel speeds", depends_on=deps)
        self.output("u_meas", 0.0, "m/s", "linear speed from the encoders", depends_on=deps)
        self.output("w_meas", 0.0, "rad/s", "angular speed from the encoders", depends_on=deps)
        self.output("z", np.zeros(3), "1", "position sensor x, y (m) and compass phi (rad)", depends_on=deps)
        self.output("dr_pose", np.zeros(3), "1", "dead-reckoned pose from the encoders", depends_on=deps)

    def setup(self) -> None:
        self.rng = np.random.default_rng(int(self.seed))
        self.dr = np.array(self.pose0, dtype=float)
        self._n = np.empty(5)
        self._prm = np.array([self.r, self.b, self.encoder_std, self.position_std, self.compass_std])

    def _measure(self) -> None:
        self.rng.standard_normal(out=self._n)
        self.u_meas, self.w_meas = measure(self._w, self._n, self._prm, self.eta_meas, self.z)

    def compute_outputs(self) -> None:
        self._measure()
        self.dr_pose[:] = self.dr

    def step(self, t: float, h: float) -> None:
        # dead reckoning over the step with the speeds measured at its start
        dead_reckon(self.dr, self.u_meas, self.w_meas, h, self.dr_pose)
        self._measure()

    def internal_state(self) -> dict[str, Any]:
        return {"rng": self.rng.bit_generator.state, "dr": self.dr}

    def set_internal_state(self, state: dict[str, Any]) -> None:
        self.setup()
        self.rng = np.random.default_rng()
        self.rng.bit_generator.state = state["rng"]
        self.dr = np.array(state["dr"], dtype=float)
