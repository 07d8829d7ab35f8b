"""TwoLinkArm FMU: the two-link robot with joint friction of seed 001 Example 2."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from fuzzycosim.fmus.common.slave import FmuStepError, FuzzySlave, integer_range, nonnegative, positive
from fuzzycosim.fmus.two_link_arm.dynamics import ArmParams, arm_integrate, arm_outputs

__all__ = ["TwoLinkArmSlave"]


class TwoLinkArmSlave(FuzzySlave):
    """Two-link arm; RK4 with ``n_substeps`` substeps per step, each split at the friction
    switches (``friction_events = 1``, see ``dynamics.integrate_switching``), inputs held;
    seeded noise."""

    uses_kernels = True

    fmu_name = "TwoLinkArm"
    fmu_description = (
        "Two-link planar robot arm with viscous, Coulomb and Stribeck joint friction and "
        "optional seeded measurement noise (seed 001 Example 2); RK4 inside do_step"
    )
    default_stop = 20.0
    default_step = 1e-3

    def declare(self) -> None:
        d = ArmParams()
        for i, (unit, desc) in enumerate([
            ("kg.m2", "p1 = lumped inertia (M11 = p1 + p2 + 2 p3 cos q2)"),
            ("kg.m2", "p2 = inertia of link 2 (M22)"),
            ("kg.m2", "p3 = coupling inertia (M12 = p2 + p3 cos q2)"),
            ("kg.m", "p4 = first-moment term of the gravity torque on joint 1"),
            ("kg.m", "p5 = first-moment term of link 2"),
        ]):
            self.parameter(f"p{i + 1}", float(d.p[i]), unit, desc, check=positive)
        self.parameter("g", d.g, "m/s2", "gravitational acceleration (0 switches gravity off)",
                       check=nonnegative)
        self.parameter("Fv", d.Fv, "N.m.s/rad", "viscous friction coefficient of joint i",
                       check=nonnegative)
        self.parameter("Fc", d.Fc, "N.m", "Coulomb friction torque of joint i", check=nonnegative)
        self.parameter("Fs", d.Fs, "N.m", "static (Stribeck peak) friction torque of joint i",
                       check=nonnegative)
        self.parameter("vs", d.vs, "rad/s", "Stribeck velocity", check=positive)
        self.parameter("q0", np.array([0.5, 0.5]), "rad", "initial joint angle q_i(0)")
        self.parameter("q_dot0", np.zeros(2), "rad/s", "initial joint velocity")
        self.parameter("noise_std", 0.0, "rad", "std of the angle measurement noise (0 = off)",
                       check=nonnegative)
        self.parameter("noise_rate_std", 0.0, "rad/s",
                       "std of the velocity measurement noise (0 = off)", check=nonnegative)
        self.parameter("seed", 1, None, "seed of the measurement noise", kind="Integer",
                       check=integer_range(0, 2**31 - 1))
        self.parameter("max_speed", 100.0, "rad/s", "joint speed beyond which a step is rejected",
                       check=positive)
        self.parameter("n_substeps", 4, None, "RK4 substeps per communication step",
                       kind="Integer", check=integer_range(1, 10000))
        self.parameter("friction_events", 1, None,
                       "1: split the substeps at the friction switches (velocity reversals, "
                       "stick and breakaway); 0: plain RK4 across them (first-order there)",
                       kind="Integer", check=integer_range(0, 1))
        self.input("tau", np.zeros(2), "N.m", "joint torque tau_i", bound=1e5)
        self.input("disturbance", np.zeros(2), "N.m", "external disturbance torque d_i")
        # both inputs are views of one row [tau1, tau2, d1, d2]: one bound check per step
        # (see FuzzySlave._bad_inputs), and that row is the integrator's input u as it is
        self._ub = np.zeros((1, 4))
        self._ub[0, :2], self._ub[0, 2:] = self.tau, self.disturbance
        self.tau, self.disturbance = self._ub[0, :2], self._ub[0, 2:]
        self._input_block = self._ub
        self.output("q", np.zeros(2), "rad", "measured joint angle (with noise if enabled)",
                    init_depends_on=("q0[1]", "q0[2]"))
        self.output("q_dot", np.zeros(2), "rad/s", "measured joint velocity (with noise if enabled)",
                    init_depends_on=("q_dot0[1]", "q_dot0[2]"))
        self.output("q_true", np.zeros(2), "rad", "true joint angle")
        self.output("q_dot_true", np.zeros(2), "rad/s", "true joint velocity")
        self.output("energy", 0.0, "J", "kinetic + potential energy")
        self.output("friction_torque", np.zeros(2), "N.m", "friction torque F(q') of joint i")
        self.x = np.zeros(4)
        self.rng = np.random.default_rng(1)

    def _params(self) -> ArmParams:
        return ArmParams(p=np.array([self.p1, self.p2, self.p3, self.p4, self.p5]), g=self.g,
                         Fv=np.array(self.Fv), Fc=np.array(self.Fc), Fs=np.array(self.Fs),
                         vs=self.vs)

    def validate(self) -> list[str]:
        problems = []
        # M positive definite for every q2: det = p2 (p1 - p3^2 cos^2 q2 / p2) > 0
        if self.p1 * self.p2 <= self.p3 ** 2:
            problems.append("parameters p1, p2, p3 give a mass matrix that is not positive "
                            f"definite (need p1 p2 > p3^2, got {self.p1 * self.p2:g} <= {self.p3 ** 2:g})")
        return problems

    def setup(self) -> None:
        self.params = self._params()
        self._A = self.params.packed()
        self.x = np.concatenate([np.array(self.q0, dtype=float), np.array(self.q_dot0, dtype=float)])
        self.rng = np.random.default_rng(int(self.seed))
        self.noise = np.zeros(4)
        self._draw_noise()

    def _draw_noise(self) -> None:
        if self.noise_std > 0 or self.noise_rate_std > 0:
            # elementwise [std, std, rate_std, rate_std] * n: the values of the two scaled halves
            scale = np.array([self.noise_std, self.noise_std, self.noise_rate_std, self.noise_rate_std])
            self.noise = self.rng.standard_normal(4) * scale

    def compute_outputs(self) -> None:
        self.energy = arm_outputs(self.x, self.noise, self._A, self.q, self.q_dot, self.q_true,
                                  self.q_dot_true, self.friction_torque)

    def step(self, t: float, h: float) -> None:
        x = arm_integrate(self.x, self._ub[0], h, int(self.n_substeps), self._A, int(self.friction_events) == 1)
        _, _, w1, w2 = x.tolist()
        if not all(math.isfinite(v) for v in x.tolist()) or max(abs(w1), abs(w2)) > self.max_speed:
            raise FmuStepError(
                f"arm diverged: joint speeds {x[2:]} rad/s exceed max_speed = {self.max_speed:g}; "
                "step rejected"
            )
        self.x = x
        self._draw_noise()
        self.compute_outputs()

    def internal_state(self) -> dict[str, Any]:
        return {"x": self.x, "noise": self.noise, "rng": self.rng.bit_generator.state}

    def set_internal_state(self, state: dict[str, Any]) -> None:
        self.params = self._params()
        self._A = self.params.packed()
        self.x = np.array(state["x"], dtype=float)
        self.noise = np.array(state["noise"], dtype=float)
        self.rng = np.random.default_rng()
        self.rng.bit_generator.state = state["rng"]
