"""CooperativeRobots FMU: two 3-link robots carrying one object (seed 000 §4)."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from fuzzycosim.fmus.common.integrate import rk4_integrate
from fuzzycosim.fmus.common.slave import FmuStepError, FuzzySlave, integer_range, nonnegative, positive
from fuzzycosim.fmus.cooperative_robots.dynamics import (
    CoopParams,
    KinematicsError,
    accelerations,
    check_conditioning,
    constraint_force,
    constraint_residual,
    coop_integrate,
    coop_outputs,
    energy,
    internal_force,
    inverse_kinematics,
    packed,
    rhs,
    state_of,
)

__all__ = ["CooperativeRobotsSlave"]


class CooperativeRobotsSlave(FuzzySlave):
    """Closed-chain plant: RK4 on the reduced dynamics in q1 = (x, y, phi), inputs held."""

    uses_kernels = True

    fmu_name = "CooperativeRobots"
    fmu_description = (
        "Two planar 3-link robots holding a common object (seed 000 Theorem 4 plant): 9 "
        "coordinates, 6 holonomic constraints, reduced dynamics in (x, y, phi), exact "
        "constraint and internal forces"
    )
    default_stop = 10.0
    default_step = 1e-3

    def declare(self) -> None:
        d = CoopParams()
        self.parameter("mo", d.mo, "kg", "object mass mo", check=positive)
        self.parameter("Io", d.Io, "kg.m2", "object inertia Io", check=positive)
        self.parameter("a1", d.a1, "kg.m2", "inertial parameters a_11..a_14 of robot 1", check=positive)
        self.parameter("a2", d.a2, "kg.m2", "inertial parameters a_21..a_24 of robot 2", check=positive)
        self.parameter("g", d.g, "m/s2", "gravitational acceleration (along -y)", check=nonnegative)
        self.parameter("q1_0", np.array([1.2, 0.95, 0.2]), "1", "initial object pose (x m, y m, phi rad)")
        self.parameter("q1_dot0", np.zeros(3), "1/s", "initial object velocity")
        self.parameter("n_substeps", 4, None, "RK4 substeps per communication step", kind="Integer",
                       check=integer_range(1, 10000))
        self.parameter("min_sigma", 0.05, "1",
                       "smallest accepted singular value of an arm's constraint Jacobian A2 (0.50 .. 0.62 "
                       "along the scenario; 0 when folded or stretched): a substep ending below it is "
                       "rejected before the arm reaches the singular configuration", check=positive)
        self.input("tau", np.zeros(6), "N.m", "joint torques tau_11..tau_23", bound=1e5)
        self.input("disturbance", np.zeros(9), "1", "generalised disturbance tau_d (N, N, N.m, N.m...)")
        # both inputs are views of one row [tau; tau_d]: one bound check per step (see
        # FuzzySlave._bad_inputs), and that row is the integrator's input u as it is
        self._ub = np.zeros((1, 15))
        self._ub[0, :6], self._ub[0, 6:] = self.tau, self.disturbance
        self.tau, self.disturbance = self._ub[0, :6], self._ub[0, 6:]
        self._input_block = self._ub
        #: the inputs' start values [tau; tau_d] (15,): the inputs the initial outputs are
        #: computed under (no step has ended yet, so no torque has been held over one)
        self._u_start = self._ub[0].copy()
        self.output("q1", np.zeros(3), "1", "object pose x (m), y (m), phi (rad)",
                    init_depends_on=("q1_0[1]", "q1_0[2]", "q1_0[3]"))
        self.output("q1_dot", np.zeros(3), "1/s", "object velocity")
        self.output("theta", np.zeros(6), "rad", "joint angles th_11..th_23")
        self.output("theta_dot", np.zeros(6), "rad/s", "joint velocities")
        self.output("lambda_I", np.zeros(6), "N", "internal part of the constraint force (squeeze)")
        self.output("lambda_c", np.zeros(6), "N", "constraint force lambda")
        self.output("residual", 0.0, "1", "largest constraint violation |phi(q)|")
        self.output("energy", 0.0, "J", "kinetic + potential energy")
        self.x = np.zeros(6)

    def _params(self) -> CoopParams:
        return dataclasses.replace(CoopParams(), mo=self.mo, Io=self.Io, a1=np.array(self.a1),
                                   a2=np.array(self.a2), g=self.g)

    def validate(self) -> list[str]:
        try:
            cfg = state_of(np.array(self.q1_0, dtype=float), np.zeros(3), self._params())
            check_conditioning(cfg.th, self.min_sigma)
        except KinematicsError as exc:
            return [f"parameter q1_0: {exc}"]
        return []

    def setup(self) -> None:
        self.params = self._params()
        self._P = packed(self.params)
        self.x = np.concatenate([np.array(self.q1_0, dtype=float), np.array(self.q1_dot0, dtype=float)])
        self._u = self._ub[0]
        self._x_next = np.empty(6)
        self._scal = np.zeros(2)

    def _outputs_python(self) -> None:
        """The outputs through the Python-level functions (same kernels): raises the cause."""
        p, x = self.params, self.x
        try:
            cfg = state_of(x[:3], x[3:], p)
        except KinematicsError as exc:
            raise FmuStepError(str(exc)) from exc
        u = self._held_inputs()
        tau, tau_d = u[:6], u[6:]
        q1dd = accelerations(cfg, x[3:], tau, tau_d)
        lam = constraint_force(cfg, x[3:], q1dd, tau, tau_d)
        self.q1[:] = x[:3]
        self.q1_dot[:] = x[3:]
        self.theta[:] = cfg.th
        self.theta_dot[:] = cfg.thd
        self.lambda_c[:] = lam
        self.lambda_I[:] = internal_force(lam, cfg.A1)
        self.residual = constraint_residual(x[:3], cfg.th, p)
        self.energy = energy(x, p)

    def _held_inputs(self) -> np.ndarray:
        """[tau; tau_d] (15,) held over the step that ended at the current communication
        point; in initialization mode their start values, whatever inputs are set: the
        force outputs then depend on no input there either, as ``InitialUnknowns`` declares
        (a host that sets the torques before ``fmi2ExitInitializationMode`` gets the same
        initial forces as one that does not)."""
        return self._u_start if self._initializing else self._u

    def compute_outputs(self) -> None:
        u = self._held_inputs()
        scal = self._scal
        if coop_outputs(self.x, u, self._P, self.q1, self.q1_dot, self.theta, self.theta_dot, self.lambda_c,
                        self.lambda_I, scal):
            self._outputs_python()  # raises with the cause
            return
        self.residual, self.energy = float(scal[0]), float(scal[1])

    def _substeps(self, t: float, h: float, u: np.ndarray) -> np.ndarray:
        """The step substep by substep through the Python-level functions (same kernels), raising
        :class:`FmuStepError` with the cause (what :func:`coop_integrate` reports by a code only)."""
        p = self.params
        n = int(self.n_substeps)
        hs = h / n
        x = self.x
        try:
            for k in range(n):  # substep by substep, each end checked for conditioning
                x = rk4_integrate(lambda tt, xx, uu: rhs(tt, xx, uu, p), t + k * hs, x, u, hs, 1)
                if np.all(np.isfinite(x)):
                    check_conditioning(inverse_kinematics(x[:3], p), self.min_sigma)
        except KinematicsError as exc:
            raise FmuStepError(f"{exc}; step rejected") from exc
        if not np.all(np.isfinite(x)):
            raise FmuStepError("the state is not finite; step rejected")
        return x

    def step(self, t: float, h: float) -> None:
        u = self._u
        x = self._x_next
        if coop_integrate(self.x, u, h, int(self.n_substeps), self._P, self.min_sigma, x):
            x = self._substeps(t, h, u)  # raises with the cause
        old = self.x
        self.x = x
        try:
            self.compute_outputs()
        except FmuStepError:
            self.x = old
            raise
        self._x_next = old

    def internal_state(self) -> dict[str, Any]:
        return {"x": self.x}

    def set_internal_state(self, state: dict[str, Any]) -> None:
        self.setup()
        self.x = np.array(state["x"], dtype=float)
