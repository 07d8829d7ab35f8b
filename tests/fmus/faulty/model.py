"""Faulty: a test FMU whose step raises on chosen input values (runtime error paths).

``x = 13`` raises ZeroDivisionError inside a helper (the innermost frame is ``_divide``),
``x = 7`` raises KeyboardInterrupt, ``x = 5`` asks the master to stop (``stop_requested``);
otherwise ``y = 2 x`` and ``v[i] = i x`` (a vector output read through the fast path).
"""

from __future__ import annotations

from fuzzycosim.fmus.common.slave import FuzzySlave

__all__ = ["FaultySlave"]


def _divide(a: float, b: float) -> float:
    return a / b


class FaultySlave(FuzzySlave):
    """``y = 2 x``, ``v = [x, 2x, 3x]``; raises on x = 13 and x = 7, stops on x = 5."""

    fmu_name = "Faulty"
    fmu_description = "Test model of the runtime's error paths"
    default_stop = 1.0
    default_step = 1e-3

    def declare(self) -> None:
        self.parameter("gain", 2.0, "1", "gain of y")
        self.input("x", 0.0, "1", "input")
        self.output("y", 0.0, "1", "gain x", depends_on=("x",))
        self.output("v", [0.0, 0.0, 0.0], "1", "i x", depends_on=("x",))
        self.stop_requested = False

    def setup(self) -> None:
        pass

    def compute_outputs(self) -> None:
        self.y = self.gain * self.x
        self.v[:] = [self.x, 2 * self.x, 3 * self.x]

    def step(self, t: float, h: float) -> None:
        if self.x == 13.0:
            _divide(1.0, 0.0)
        if self.x == 7.0:
            raise KeyboardInterrupt
        if self.x == 5.0:
            self.stop_requested = True
        self.compute_outputs()
