"""CarKinematicController FMU: seed 002 kinematic law with fuzzy, constant or linear gains."""

from __future__ import annotations

from typing import Any

import numpy as np

from fuzzycosim.controllers.car import FuzzyGainScheduler, kinematic_controller_step
from fuzzycosim.fmus.common.slave import FmuStepError, FuzzySlave, integer_range, nonnegative, positive

__all__ = ["CarKinematicControllerSlave"]


class CarKinematicControllerSlave(FuzzySlave):
    """e = R(phi)(qr - q); (24) with gains from the 45-rule fuzzy scheduler (gain_mode 0),
    constants (65) (1) or the linear law (66) (2); adaptive kinematics (41); commands (48)."""

    uses_kernels = True

    fmu_name = "CarKinematicController"
    fmu_description = (
        "Kinematic controller of seed 002: fuzzy-scheduled gains (45 rules), constant (65) or linear "
        "(66) gains, adaptive kinematic parameters (41), wheel-speed commands (48)"
    )
    default_stop = 20.0
    default_step = 1e-3

    def declare(self) -> None:
        self.parameter("gain_mode", 0, None, "0 fuzzy scheduler, 1 constant (65), 2 linear (66)", kind="Integer",
                       check=integer_range(0, 2))
        self.parameter("k", 5.0, "1", "constant / linear gain k of (65)/(66)", check=positive)
        self.parameter("gamma", 0.005, "1", "adaptation gain gamma of (41)", check=nonnegative)
        self.parameter("delta", 20.75, "1", "adaptation gain delta of (41) (as printed)", check=nonnegative)
        self.parameter("a0", 0.8 / 0.15, "1/m", "initial estimate of a = 1/r (80 % of true, GUESS)", check=positive)
        self.parameter("b0", 0.8 * 0.75 / 0.15, "1", "initial estimate of beta = b/r (80 %, GUESS)", check=positive)
        self.input("q", np.array([-3.0, 2.0, 5.68]), "1", "fed-back pose (EKF or dead reckoning)")
        self.input("qr", np.array([0.0, 0.0, 3.48]), "1", "reference pose")
        self.input("ur", 1.0, "m/s", "reference linear speed")
        self.input("vr", 0.0, "rad/s", "reference angular speed")
        self._qb = np.zeros((1, 6))
        for name, view in (("q", self._qb[0, :3]), ("qr", self._qb[0, 3:])):
            view[:] = getattr(self, name)
            setattr(self, name, view)
        self._input_block = self._qb
        self._input_scalars = ("ur", "vr")
        deps = tuple(self.input_names("q") + self.input_names("qr") + ["ur", "vr"])
        for name, n, unit, desc in [("eta_c", 2, "rad/s", "wheel-speed commands (48)"),
                                    ("e", 3, "1", "tracking error ex (m), ey (m), e_phi (rad)"),
                                    ("gains", 3, "1", "kx, ky, kf in use")]:
            self.output(name, np.zeros(n), unit, desc, depends_on=deps)
        for name, unit, desc in [("uc", "m/s", "commanded linear speed (24)"),
                                 ("vc", "rad/s", "commanded angular speed (24)"),
                                 ("a_hat", "1/m", "estimate of 1/r"), ("b_hat", "1", "estimate of b/r")]:
            self.output(name, 0.0, unit, desc, depends_on=deps)

    def setup(self) -> None:
        self.sched = FuzzyGainScheduler()
        self._sched_args = self.sched.kernel_arguments()
        self._ab = np.array([float(self.a0), float(self.b0)])  # estimates of a = 1/r, beta = b/r (41)
        self._last = np.zeros(6)  # [ex, ey, e_phi, uc, vc, ky] of the last control
        self._have_last = False
        self._uv = np.zeros(2)

    def _control(self, h: float) -> None:
        """(41) over ``h`` with the last control (none when ``h`` is 0), then (24) and (48)."""
        ok = kinematic_controller_step(self.q, self.qr, float(self.ur), float(self.vr), int(self.gain_mode),
                                       float(self.k), *self._sched_args, self._ab, float(self.gamma),
                                       float(self.delta), self._last, h, self.e, self.gains, self.eta_c, self._uv)
        if not ok:
            raise FmuStepError(f"commands are not finite (q = {self.q}, qr = {self.qr}, "
                               f"a = {self._ab[0]:g}, b = {self._ab[1]:g})")
        self.uc, self.vc = float(self._uv[0]), float(self._uv[1])
        self.a_hat, self.b_hat = float(self._ab[0]), float(self._ab[1])
        self._have_last = True

    def compute_outputs(self) -> None:
        self._control(0.0)

    def step(self, t: float, h: float) -> None:
        self._control(h if self._have_last else 0.0)

    def internal_state(self) -> dict[str, Any]:
        return {"ab": self._ab.copy(), "last": self._last.copy() if self._have_last else None}

    def set_internal_state(self, state: dict[str, Any]) -> None:
        self.setup()
        self._ab[:] = np.asarray(state["ab"], dtype=float)
        last = state["last"]
        self._have_last = last is not None
        if last is not None:
            self._last[:] = np.asarray(last, dtype=float)
