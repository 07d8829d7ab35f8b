"""ObjectReference FMU: the desired object path and squeeze of seed 000 §4."""

from __future__ import annotations

import math

import numpy as np

from fuzzycosim.controllers.jit import kernel
from fuzzycosim.fmus.common.slave import FuzzySlave, nonnegative

__all__ = ["ObjectReferenceSlave", "object_reference_into"]


@kernel
def object_reference_into(t: float, center: np.ndarray, r: float, w: float, phi_d: float, squeeze: float,
                          q1d: np.ndarray, q1d_dot: np.ndarray, q1d_ddot: np.ndarray,
                          lambda_gd: np.ndarray) -> None:
    """The desired object motion and internal force of seed 000 §4 at time ``t``, in place.

    ``q1d = [cx + r cos wt, cy + r sin wt, phi_d]`` with its first and second derivatives,
    and ``lambda_gd = squeeze [cos phi_d, sin phi_d, 0, -cos phi_d, -sin phi_d, 0]``.

    Parameters
    ----------
    t : float
        Time, s.
    center : ndarray, shape (2,)
        Centre of the circle (cx, cy), m.
    r, w, phi_d, squeeze : float
        Radius (m), angular frequency (rad/s), object angle (rad), squeeze force (N).
    q1d, q1d_dot, q1d_ddot : ndarray, shape (3,)
        Output: desired pose, velocity, acceleration.
    lambda_gd : ndarray, shape (6,)
        Output: desired internal force, N.
    """
    c, s = math.cos(w * t), math.sin(w * t)
    q1d[0] = center[0] + r * c
    q1d[1] = center[1] + r * s
    q1d[2] = phi_d
    q1d_dot[0] = -r * w * s
    q1d_dot[1] = r * w * c
    q1d_dot[2] = 0.0
    q1d_ddot[0] = -r * w * w * c
    q1d_ddot[1] = -r * w * w * s
    q1d_ddot[2] = 0.0
    cp, sp = math.cos(phi_d), math.sin(phi_d)
    lambda_gd[0] = squeeze * cp
    lambda_gd[1] = squeeze * sp
    lambda_gd[2] = squeeze * 0.0
    lambda_gd[3] = squeeze * -cp
    lambda_gd[4] = squeeze * -sp
    lambda_gd[5] = squeeze * 0.0


class ObjectReferenceSlave(FuzzySlave):
    """q1d = [cx + r cos(w t), cy + r sin(w t), phi_d] and the internal-force command."""

    fmu_name = "ObjectReference"
    fmu_description = (
        "Desired object motion q1d(t) = [cx + r cos wt, cy + r sin wt, phi_d], its derivatives, "
        "and the desired internal force lambda_gd (squeeze) of seed 000 §4"
    )
    default_stop = 10.0
    default_step = 1e-3
    uses_kernels = True

    def declare(self) -> None:
        self.parameter("center", np.array([1.0, 1.0]), "m", "centre of the circle (cx, cy)")
        self.parameter("radius", 0.25, "m", "radius r", check=nonnegative)
        self.parameter("omega", 1.0, "rad/s", "angular frequency w")
        self.parameter("phi_d", 0.25, "rad", "desired object angle")
        self.parameter("squeeze", 40.0, "N", "desired squeeze force (40 N in seed 000)", check=nonnegative)
        self.output("q1d", np.zeros(3), "1", "desired pose (x m, y m, phi rad)")
        self.output("q1d_dot", np.zeros(3), "1/s", "desired velocity")
        self.output("q1d_ddot", np.zeros(3), "1/s2", "desired acceleration")
        self.output("squeeze_force", 0.0, "N", "desired squeeze magnitude")
        self.output("lambda_gd", np.zeros(6), "N", "desired internal force 40 [c, s, 0, -c, -s, 0] at phi_d")
        self.time = 0.0

    def setup(self) -> None:
        self.time = self.start_time

    def compute_outputs(self) -> None:
        object_reference_into(self.time, self.center, self.radius, self.omega, self.phi_d, self.squeeze,
                              self.q1d, self.q1d_dot, self.q1d_ddot, self.lambda_gd)
        self.squeeze_force = self.squeeze

    def step(self, t: float, h: float) -> None:
        self.time = t + h
        self.compute_outputs()

    def internal_state(self) -> dict[str, float]:
        return {"time": self.time}

    def set_internal_state(self, state: dict[str, float]) -> None:
        self.time = float(state["time"])
