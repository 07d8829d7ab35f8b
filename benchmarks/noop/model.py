"""NoOp FMU: one input, one output, ``y = x`` on every step (the orchestration benchmark's
trivial model: what remains of a step's cost is FMI and orchestration)."""

from __future__ import annotations

from fuzzycosim.fmus.common.slave import FuzzySlave

__all__ = ["NoOpSlave"]


class NoOpSlave(FuzzySlave):
    """``y(t + h) = x(t)``: no computation."""

    fmu_name = "NoOp"
    fmu_description = "Benchmark model: copies its input to its output on every step"
    default_stop = 1.0
    default_step = 1e-3

    def declare(self) -> None:
        self.input("x", 0.0, "1", "input")
        self.output("y", 0.0, "1", "output (the input of the last step)")

    def setup(self) -> None:
        pass

    def compute_outputs(self) -> None:
        pass

    def step(self, t: float, h: float) -> None:
        self.y = self.x
