"""InvertedPendulum FMU: the cart-pole plant of seed 001 Example 1."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from fuzzycosim.fmus.common.slave import FmuStepError, FuzzySlave, at_least, integer_range, positive
from fuzzycosim.fmus.inverted_pendulum.dynamics import PendulumParams, pendulum_integrate

__all__ = ["InvertedPendulumSlave"]


class InvertedPendulumSlave(FuzzySlave):
    """Cart-pole plant; RK4 with ``n_substeps`` equal substeps per step, inputs held."""

    uses_kernels = True

    fmu_name = "InvertedPendulum"
    fmu_description = (
        "Inverted pendulum on a cart (seed 001 Example 1, Wang's benchmark); "
        "RK4 inside do_step, inputs held over the step"
    )
    default_stop = 20.0
    default_step = 1e-3

    def declare(self) -> None:
        self.parameter("mc", 1.0, "kg", "cart mass mc", check=positive)
        self.parameter("m", 0.1, "kg", "pole mass m", check=positive)
        self.parameter("l", 0.5, "m", "half length of the pole l", check=positive)
        self.parameter("g", 9.8, "m/s2", "gravitational acceleration g", check=positive)
        self.parameter("angle0", np.pi / 60, "rad", "initial angle x1(0)")
        self.parameter("angular_velocity0", 0.0, "rad/s", "initial angular velocity x2(0)")
        self.parameter(
            "max_angle", 1.4, "rad", "angle beyond which the run is rejected (|x1| < pi/2)",
            check=at_least(0.0),
        )
        self.parameter(
            "n_substeps", 4, None, "RK4 substeps per communication step",
            kind="Integer", check=integer_range(1, 10000),
        )
        self.input("force", 0.0, "N", "force on the cart u", bound=1e6)
        self.input("disturbance", 0.0, "rad/s2", "additive angular-acceleration disturbance d")
        self.output("angle", 0.0, "rad", "pole angle x1 from the upright",
                    init_depends_on=("angle0",))
        self.output("angular_velocity", 0.0, "rad/s", "angular velocity x2",
                    init_depends_on=("angular_velocity0",))
        self.x = np.zeros(2)

    def validate(self) -> list[str]:
        if abs(self.angle0) >= self.max_angle:
            return [f"parameter angle0 = {self.angle0:g} is outside |angle| < max_angle"]
        if self.max_angle >= np.pi / 2:
            return [f"parameter max_angle = {self.max_angle:g} must be < pi/2 (g(x) > 0)"]
        return []

    def setup(self) -> None:
        self.params = PendulumParams(mc=self.mc, m=self.m, l=self.l, g=self.g)
        self.x = np.array([self.angle0, self.angular_velocity0])
        self._x_next = np.empty(2)

    def compute_outputs(self) -> None:
        self.angle = float(self.x[0])
        self.angular_velocity = float(self.x[1])

    def step(self, t: float, h: float) -> None:
        p = self.params
        x = self._x_next
        pendulum_integrate(self.x, self.force, self.disturbance, h, self.n_substeps, p.mc, p.m, p.l, p.g, x)
        x1, x2 = float(x[0]), float(x[1])
        if not (math.isfinite(x1) and math.isfinite(x2)) or abs(x1) > self.max_angle:
            raise FmuStepError(
                f"pendulum left its region: angle = {x[0]:.6g} rad (|angle| must stay < "
                f"max_angle = {self.max_angle:g}); step rejected"
            )
        self._x_next = self.x  # the two state buffers swap: the old one is written next step
        self.x = x
        self.compute_outputs()

    def internal_state(self) -> dict[str, Any]:
        return {"x": self.x}

    def set_internal_state(self, state: dict[str, Any]) -> None:
        self.x = np.array(state["x"], dtype=float)
        self._x_next = np.empty(2)
        self.params = PendulumParams(mc=self.mc, m=self.m, l=self.l, g=self.g)
