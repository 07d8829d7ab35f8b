"""CarKinematicController FMU: seed 002 kinematic law with fuzzy, constant or linear gains."""

from __future__ import annotations

from typing import Any

import numpy as np

from fuzzycosim.controllers.car import (
    AdaptiveKinematics,
    FuzzyGainScheduler,
    constant_gains,
    kinematic_commands,
    linear_gains,
    tracking_error,
)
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
        self.adaptive = AdaptiveKinematics(self.a0, self.b0, self.gamma, self.delta)
        self._last: tuple[np.ndarray, float, float, float] | None = None

    def compute_outputs(self) -> None:
        q, qr = np.array(self.q), np.array(self.qr)
        e = tracking_error(qr, q)
        mode = int(self.gain_mode)
        k = (self.sched.gains(*e) if mode == 0 else constant_gains(*e, k=self.k) if mode == 1
             else linear_gains(*e, k=self.k))
        uc, vc = kinematic_commands(e, float(self.ur), float(self.vr), k)
        eta_c = self.adaptive.commands(uc, vc)
        if not np.all(np.isfinite(eta_c)):
            raise FmuStepError(f"commands are not finite: {eta_c}")
        self.eta_c[:] = eta_c
        self.e[:] = e
        self.gains[:] = k
        self.uc, self.vc = uc, vc
        self.a_hat, self.b_hat = self.adaptive.a, self.adaptive.b
        self._last = (e, uc, vc, float(k[1]))

    def step(self, t: float, h: float) -> None:
        if self._last is not None:
            e, uc, vc, ky = self._last
            self.adaptive.adapt(e, uc, vc, ky, h)
        self.compute_outputs()

    def internal_state(self) -> dict[str, Any]:
        last = None if self._last is None else [self._last[0], *self._last[1:]]
        return {"ab": np.array([self.adaptive.a, self.adaptive.b]), "last": last}

    def set_internal_state(self, state: dict[str, Any]) -> None:
        self.setup()
        self.adaptive.a, self.adaptive.b = (float(v) for v in state["ab"])
        last = state["last"]
        self._last = None if last is None else (np.array(last[0]), float(last[1]), float(last[2]), float(last[3]))
