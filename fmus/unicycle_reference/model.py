"""UnicycleReference FMU: the reference vehicle (22) of seed 002."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from fuzzycosim.controllers.jit import kernel
from fuzzycosim.fmus.common.slave import FuzzySlave

__all__ = ["UnicycleReferenceSlave", "unicycle_pose_into"]


@kernel
def unicycle_pose_into(pose0: np.ndarray, t: float, u: float, w: float, qr: np.ndarray) -> None:
    """Exact solution of the reference unicycle (22) at time ``t`` into ``qr`` (3,).

    ``x = x0 + (u / w) (sin(phi0 + w t) - sin phi0)``, ``y = y0 - (u / w) (cos(phi0 + w t)
    - cos phi0)``, ``phi = phi0 + w t``; for ``|w| <= 1e-12`` the straight line
    ``x = x0 + u t cos phi0``, ``y = y0 + u t sin phi0``, ``phi = phi0``.

    Parameters
    ----------
    pose0 : ndarray, shape (3,)
        Initial pose x (m), y (m), phi (rad).
    t : float
        Time since the start, s.
    u, w : float
        Linear (m/s) and angular (rad/s) speed.
    qr : ndarray, shape (3,)
        Output: the pose.
    """
    x0, y0, p0 = pose0[0], pose0[1], pose0[2]
    if abs(w) > 1e-12:
        qr[0] = x0 + u / w * (math.sin(p0 + w * t) - math.sin(p0))
        qr[1] = y0 - u / w * (math.cos(p0 + w * t) - math.cos(p0))
        qr[2] = p0 + w * t
    else:
        qr[0] = x0 + u * t * math.cos(p0)
        qr[1] = y0 + u * t * math.sin(p0)
        qr[2] = p0


class UnicycleReferenceSlave(FuzzySlave):
    """x' = ur cos phi, y' = ur sin phi, phi' = vr, integrated exactly."""

    fmu_name = "UnicycleReference"
    fmu_description = "Reference unicycle of seed 002 (22): constant ur, vr from an initial pose, exact solution"
    default_stop = 20.0
    default_step = 1e-4
    uses_kernels = True

    def declare(self) -> None:
        self.parameter("ur", 1.0, "m/s", "reference linear speed ur (GUESS, > 0)")
        self.parameter("vr", 0.0, "rad/s", "reference angular speed vr (GUESS: Theorem 2 needs vr -> 0)")
        self.parameter("pose0", np.array([0.0, 0.0, 3.48]), "1", "initial reference pose (seed 002)")
        self.output("qr", np.zeros(3), "1", "reference pose x (m), y (m), phi (rad)")
        self.output("u_ref", 0.0, "m/s", "ur")
        self.output("v_ref", 0.0, "rad/s", "vr")

    def setup(self) -> None:
        self.time = self.start_time

    def compute_outputs(self) -> None:
        u, w = self.ur, self.vr
        unicycle_pose_into(self.pose0, self.time, u, w, self.qr)
        self.u_ref, self.v_ref = u, w

    def step(self, t: float, h: float) -> None:
        self.time = t + h
        self.compute_outputs()

    def internal_state(self) -> dict[str, Any]:
        return {"time": self.time}

    def set_internal_state(self, state: dict[str, Any]) -> None:
        self.time = float(state["time"])
