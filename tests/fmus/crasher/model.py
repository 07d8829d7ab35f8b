"""Crasher: a test FMU that ends its host process the way a broken binary does.

``mode`` chooses how, once the simulation time reaches ``at``: 1 a segmentation fault (a
write at address 0), 2 ``abort()``, 3 the C library's ``exit(3)``, 4 a log message
``"%s%s%n"`` (a printf format with no arguments: through an unguarded logger proxy it
reads and writes through garbage pointers), 6 that message, then ``abort()`` at the
next step (the message, delivered when its step returned, is the last line of the crash
record). Every step logs one line ``step <k> at t = <t>``; with ``chatter > 0`` a line
of ``chatter`` bytes more.
"""

from __future__ import annotations

import ctypes
import os
import signal

from fuzzycosim.fmus.common.slave import FuzzySlave

__all__ = ["CrasherSlave"]


class CrasherSlave(FuzzySlave):
    """``y = x``; crashes (``mode``) at ``t >= at``; logs every step."""

    fmu_name = "Crasher"
    fmu_description = "Test model that crashes its host process on request"
    default_stop = 1.0
    default_step = 1e-3

    def declare(self) -> None:
        self.parameter("mode", 0, None, "0 none, 1 segfault, 2 abort, 3 exit(3), 4 a '%s%s%n' log message, 6 and abort",
                       kind="Integer")
        self.parameter("at", 0.005, "s", "time of the crash")
        self.parameter("chatter", 0, None, "extra bytes logged per step", kind="Integer")
        self.input("x", 0.0, "1", "input")
        self.output("y", 0.0, "1", "x", depends_on=("x",))
        self.k = 0
        self.logged = False

    def setup(self) -> None:
        pass

    def compute_outputs(self) -> None:
        self.y = self.x

    def step(self, t: float, h: float) -> None:
        self.k += 1
        self.log(f"step {self.k} at t = {t:g}" + (" " + "c" * int(self.chatter) if self.chatter > 0 else ""))
        mode = int(self.mode)
        if mode and t + h >= self.at:
            libc = ctypes.CDLL(None)
            if mode == 1:
                ctypes.memset(0, 0, 1)  # a write at address 0 (page 0 may be mapped for reading)
                os.kill(os.getpid(), signal.SIGSEGV)
            elif mode == 2:
                libc.abort()
            elif mode == 3:
                libc.exit(3)
            elif mode == 4 or (mode == 6 and not self.logged):
                self.log("%s%s%n")
                self.logged = True
            elif mode == 6:
                libc.abort()
        self.compute_outputs()
