"""ReferenceGenerator FMU: desired commands yd, yd', yd'' on three channels."""

from __future__ import annotations

import numpy as np

from fuzzycosim.fmus.common.slave import NO_UNIT, FuzzySlave, nonnegative
from fuzzycosim.fmus.reference_generator.signals import sinusoid_into

__all__ = ["ReferenceGeneratorSlave", "N_CHANNELS"]

N_CHANNELS = 3


class ReferenceGeneratorSlave(FuzzySlave):
    """Three sinusoidal channels; outputs are exact at the communication points."""

    uses_kernels = True

    fmu_name = "ReferenceGenerator"
    fmu_description = (
        "Desired commands y = offset + amplitude sin(omega t + phase) and their first "
        "and second derivatives, three channels"
    )
    default_stop = 20.0
    default_step = 1e-3

    def declare(self) -> None:
        n = N_CHANNELS
        # the commands take the unit of what they feed (an angle, a disturbance): no unit
        self.parameter("offset", np.zeros(n), NO_UNIT, "offset of channel i (unit of the command)")
        self.parameter("amplitude", np.zeros(n), NO_UNIT, "amplitude of channel i (unit of the command)",
                       check=nonnegative)
        self.parameter("omega", np.ones(n), "rad/s", "angular frequency of channel i")
        self.parameter("phase", np.zeros(n), "rad", "phase of channel i")
        self.output("y", np.zeros(n), NO_UNIT, "command yd of channel i",
                    init_depends_on=())
        self.output("dy", np.zeros(n), NO_UNIT, "first derivative of the command (unit of the command per s)")
        self.output("ddy", np.zeros(n), NO_UNIT, "second derivative of the command (unit of the command per s2)")
        self.time = 0.0

    def setup(self) -> None:
        self.time = self.start_time

    def compute_outputs(self) -> None:
        sinusoid_into(self.time, self.offset, self.amplitude, self.omega, self.phase, self.y, self.dy, self.ddy)

    def step(self, t: float, h: float) -> None:
        self.time = t + h
        self.compute_outputs()

    def internal_state(self) -> dict[str, float]:
        return {"time": self.time}

    def set_internal_state(self, state: dict[str, float]) -> None:
        self.time = float(state["time"])
