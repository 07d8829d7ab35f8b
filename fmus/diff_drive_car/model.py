"""DiffDriveCar FMU: the LABMATE differential-drive car of seed 002."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from fuzzycosim.fmus.common.slave import FmuParameterError, FmuStepError, FuzzySlave, integer_range, positive
from fuzzycosim.fmus.diff_drive_car.dynamics import CarIntegrator, CarParams

__all__ = ["DiffDriveCarSlave"]


class DiffDriveCarSlave(FuzzySlave):
    """Kinematics (8) and dynamics (9) in wheel speeds; RK4 inside do_step, inputs held."""

    fmu_name = "DiffDriveCar"
    fmu_description = (
        "Non-holonomic differential-drive car (seed 002 (8)-(9), LABMATE parameters): wheel "
        "torques in, pose and wheel speeds out; lateral-slip disturbance input"
    )
    default_stop = 20.0
    default_step = 1e-4

    def declare(self) -> None:
        d = CarParams()
        for name, unit, desc in (("b", "m", "half axle length b"), ("r", "m", "wheel radius r"),
                                 ("d", "m", "distance from the axle to the mass centre d"),
                                 ("mc", "kg", "platform mass mc"), ("mw", "kg", "wheel mass mw"),
                                 ("Ic", "kg.m2", "platform inertia Ic"), ("Iw", "kg.m2", "wheel inertia Iw"),
                                 ("Im", "kg.m2", "wheel inertia about a diameter Im")):
            self.parameter(name, getattr(d, name), unit, f"{desc} (LABMATE)", check=positive)
        self.parameter("pose0", np.array([-3.0, 2.0, 5.68]), "1", "initial pose x (m), y (m), phi (rad)")
        self.parameter("eta0", np.zeros(2), "rad/s", "initial wheel speeds")
        self.parameter("n_substeps", 1, None, "RK4 substeps per communication step", kind="Integer",
                       check=integer_range(1, 10000))
        self.parameter("tau_max", 1e9, "N.m",
                       "largest accepted wheel torque |tau_r|, |tau_l| (seed 002 prints no actuator limit; "
                       "the default is far above what the paper's law commands, a step above it is rejected)",
                       check=positive)
        self.parameter("eta_max", 1e4, "rad/s",
                       "largest wheel speed before a step is rejected as diverged", check=positive)
        self.input("tau", np.zeros(2), "N.m", "wheel torques tau_r, tau_l")
        self.input("slip", 0.0, "m/s", "lateral slip velocity along world y (disturbance)")
        self.output("pose", np.zeros(3), "1", "pose x (m), y (m), phi (rad)")
        self.output("eta", np.zeros(2), "rad/s", "wheel speeds (right, left)")
        self.x = np.zeros(5)

    def _params(self) -> CarParams:
        return dataclasses.replace(CarParams(), b=self.b, r=self.r, d=self.d, mc=self.mc, mw=self.mw,
                                   Ic=self.Ic, Iw=self.Iw, Im=self.Im)

    def setup(self) -> None:
        self.params = self._params()
        try:
            self.integrator = CarIntegrator(self.params)
        except ValueError as exc:
            raise FmuParameterError(str(exc)) from None
        self.x = np.concatenate([np.array(self.pose0, dtype=float), np.array(self.eta0, dtype=float)])

    def compute_outputs(self) -> None:
        self.pose[:] = self.x[:3]
        self.eta[:] = self.x[3:]

    def step(self, t: float, h: float) -> None:
        for i, side in enumerate(("tau_r", "tau_l")):
            if abs(float(self.tau[i])) > self.tau_max:
                raise FmuStepError(f"torque {side} = {float(self.tau[i]):.6g} N m exceeds tau_max = "
                                   f"{self.tau_max:g} N m; step rejected")
        x = self.integrator.integrate(self.x, float(self.tau[0]), float(self.tau[1]), float(self.slip), h,
                                      self.n_substeps)
        if not np.all(np.isfinite(x)) or np.max(np.abs(x[3:])) > self.eta_max:
            raise FmuStepError(f"car diverged: wheel speeds {x[3:]} rad/s; step rejected")
        self.x = x
        self.compute_outputs()

    def internal_state(self) -> dict[str, Any]:
        return {"x": self.x}

    def set_internal_state(self, state: dict[str, Any]) -> None:
        self.params = self._params()
        try:
            self.integrator = CarIntegrator(self.params)
        except ValueError as exc:
            raise FmuParameterError(str(exc)) from None
        self.x = np.array(state["x"], dtype=float)
