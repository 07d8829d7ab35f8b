"""DiffDriveCar FMU: the LABMATE differential-drive car of seed 002."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from fuzzycosim.controllers.jit import kernel
from fuzzycosim.fmus.common.slave import FmuParameterError, FmuStepError, FuzzySlave, integer_range, positive
from fuzzycosim.fmus.diff_drive_car.dynamics import CarParams, car_integrate, packed

__all__ = ["DiffDriveCarSlave", "car_step"]


@kernel
def car_step(x: np.ndarray, tau: np.ndarray, slip: float, h: float, n_sub: int, K: np.ndarray, tau_max: float,
             eta_max: float, out: np.ndarray, pose: np.ndarray, eta: np.ndarray) -> int:
    """One step of the plant: torque limits, :func:`car_integrate`, divergence check, outputs.

    Parameters
    ----------
    x : ndarray, shape (5,)
        State ``[x, y, phi, wr, wl]`` at ``t`` (not modified).
    tau : ndarray, shape (2,)
        Wheel torques, N m.
    slip, h : float
        Slip velocity (m/s) and step length (s).
    n_sub : int
        RK4 substeps.
    K : ndarray, shape (5,)
        Packed constants (:func:`fmus.diff_drive_car.dynamics.packed`).
    tau_max, eta_max : float
        Largest accepted torque and wheel speed.
    out : ndarray, shape (5,)
        Output: the state at ``t + h``.
    pose, eta : ndarray, shapes (3,), (2,)
        Outputs, written only when the step is accepted.

    Returns
    -------
    int
        0 accepted; 1 (2) ``|tau_r|`` (``|tau_l|``) above ``tau_max``; 3 not finite or a
        wheel speed above ``eta_max``.
    """
    if abs(tau[0]) > tau_max:
        return 1
    if abs(tau[1]) > tau_max:
        return 2
    car_integrate(x, tau[0], tau[1], slip, h, n_sub, K, out)
    for i in range(5):
        if not math.isfinite(out[i]):
            return 3
    if abs(out[3]) > eta_max or abs(out[4]) > eta_max:
        return 3
    for i in range(3):
        pose[i] = out[i]
    eta[0] = out[3]
    eta[1] = out[4]
    return 0


class DiffDriveCarSlave(FuzzySlave):
    """Kinematics (8) and dynamics (9) in wheel speeds; RK4 inside do_step, inputs held."""

    uses_kernels = True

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
        self._tb = np.zeros((1, 2))
        self._tb[0] = self.tau
        self.tau = self._tb[0]
        self._input_block = self._tb
        self._input_scalars = ("slip",)
        self.output("pose", np.zeros(3), "1", "pose x (m), y (m), phi (rad)")
        self.output("eta", np.zeros(2), "rad/s", "wheel speeds (right, left)")
        self.x = np.zeros(5)

    def _params(self) -> CarParams:
        return dataclasses.replace(CarParams(), b=self.b, r=self.r, d=self.d, mc=self.mc, mw=self.mw,
                                   Ic=self.Ic, Iw=self.Iw, Im=self.Im)

    def setup(self) -> None:
        self.params = self._params()
        try:
            self.K = packed(self.params)
        except ValueError as exc:
            raise FmuParameterError(str(exc)) from None
        self.x = np.concatenate([np.array(self.pose0, dtype=float), np.array(self.eta0, dtype=float)])
        self._x_next = np.empty(5)

    def compute_outputs(self) -> None:
        self.pose[:] = self.x[:3]
        self.eta[:] = self.x[3:]

    def step(self, t: float, h: float) -> None:
        code = car_step(self.x, self.tau, self.slip, h, self.n_substeps, self.K, self.tau_max, self.eta_max,
                        self._x_next, self.pose, self.eta)
        if code == 1 or code == 2:
            i = code - 1
            raise FmuStepError(f"torque {('tau_r', 'tau_l')[i]} = {float(self.tau[i]):.6g} N m exceeds tau_max = "
                               f"{self.tau_max:g} N m; step rejected")
        if code:
            raise FmuStepError(f"car diverged: wheel speeds {self._x_next[3:]} rad/s; step rejected")
        self.x, self._x_next = self._x_next, self.x  # the two state buffers swap

    def internal_state(self) -> dict[str, Any]:
        return {"x": self.x}

    def set_internal_state(self, state: dict[str, Any]) -> None:
        self.params = self._params()
        try:
            self.K = packed(self.params)
        except ValueError as exc:
            raise FmuParameterError(str(exc)) from None
        self.x = np.array(state["x"], dtype=float)
        self._x_next = np.empty(5)
