"""ObjectReference FMU: the desired object path and squeeze of seed 000 §4."""

from __future__ import annotations

import numpy as np

from fuzzycosim.fmus.common.slave import FuzzySlave, nonnegative

__all__ = ["ObjectReferenceSlave"]


class ObjectReferenceSlave(FuzzySlave):
    """q1d = [cx + r cos(w t), cy + r sin(w t), phi_d] and the internal-force command."""

    fmu_name = "ObjectReference"
    fmu_description = (
        "Desired object motion q1d(t) = [cx + r cos wt, cy + r sin wt, phi_d], its derivatives, "
        "and the desired internal force lambda_gd (squeeze) of seed 000 §4"
    )
    default_stop = 10.0
    default_step = 1e-3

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
        t, w, r = self.time, self.omega, self.radius
        c, s = np.cos(w * t), np.sin(w * t)
        self.q1d[:] = [self.center[0] + r * c, self.center[1] + r * s, self.phi_d]
        self.q1d_dot[:] = [-r * w * s, r * w * c, 0.0]
        self.q1d_ddot[:] = [-r * w * w * c, -r * w * w * s, 0.0]
        self.squeeze_force = self.squeeze
        cp, sp = np.cos(self.phi_d), np.sin(self.phi_d)
        self.lambda_gd[:] = self.squeeze * np.array([cp, sp, 0.0, -cp, -sp, 0.0])

    def step(self, t: float, h: float) -> None:
        self.time = t + h
        self.compute_outputs()

    def internal_state(self) -> dict[str, float]:
        return {"time": self.time}

    def set_internal_state(self, state: dict[str, float]) -> None:
        self.time = float(state["time"])
