"""Monolithic reference of the pendulum scenarios: the same functions, no FMI.

A plain loop over the plant's integrator kernel (RK4 substeps, ``integrate``), the reference sinusoids and
``controllers.AdaptiveFuzzyController`` on the same zero-order-hold schedule as the
orchestrator's Gauss-Seidel order (plant, generators, controller). It proves the
co-simulation right (equal trajectories to round-off) and is the speed limit the
orchestrator is measured against.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from fuzzycosim.fmus.common.slave import FuzzySlave
from fuzzycosim.fmus.fb_controller.model import FBControllerSlave
from fuzzycosim.fmus.ffb_controller.model import FFBControllerSlave
from fuzzycosim.fmus.inverted_pendulum.dynamics import PendulumParams, integrate
from fuzzycosim.fmus.inverted_pendulum.model import InvertedPendulumSlave
from fuzzycosim.fmus.reference_generator.model import ReferenceGeneratorSlave
from fuzzycosim.fmus.reference_generator.signals import sinusoid

__all__ = ["run_pendulum", "configured_slave"]

NS = 1_000_000_000


def configured_slave(cls: type[FuzzySlave], parameters: dict[str, float]) -> FuzzySlave:
    """An FMU class instantiated in-process (no FMI) only to read its parameter values.

    Parameters
    ----------
    cls : type
        Slave class.
    parameters : dict
        ``{fmi_name: value}`` applied over the defaults.
    """
    slave = cls(instance_name="monolithic", resources=None)
    setters = {m.name: slave._setters[m.vr] for m in slave.meta}
    for name, value in parameters.items():
        setters[name](value)
    return slave


def run_pendulum(
    system: Any, overrides: dict[str, float] | None = None, n_steps: int | None = None
) -> dict[str, np.ndarray]:
    """Run a pendulum scenario (``pendulum-ffb`` or ``pendulum-fb``) as a plain loop.

    Parameters
    ----------
    system : orchestrator.SystemStructure
        The scenario (its components' parameters are used).
    overrides : dict, optional
        ``{"instance.variable": value}`` as given to the execution (e.g. the design).
    n_steps : int, optional
        Number of base steps (default: the whole run).

    Returns
    -------
    dict
        ``time``, ``plant.angle``, ``plant.angular_velocity``, ``controller.u[1]``,
        ``controller.e[1]``: arrays of shape (n_steps + 1,).
    """
    overrides = overrides or {}

    def params(inst: str) -> dict[str, float]:
        p = dict(system.components[inst].parameters)
        p.update({k.partition(".")[2]: v for k, v in overrides.items() if k.startswith(inst + ".")})
        return p

    ctrl_cls = {"FFBController": FFBControllerSlave, "FBController": FBControllerSlave}[
        system.components["controller"].fmu
    ]
    plant_s = configured_slave(InvertedPendulumSlave, params("plant"))
    ref_s = configured_slave(ReferenceGeneratorSlave, params("reference"))
    dist_s = configured_slave(ReferenceGeneratorSlave, params("disturbance"))
    ctrl_s = configured_slave(ctrl_cls, params("controller"))
    ctrl_s.setup()
    ctrl = ctrl_s.ctrl
    assert ctrl is not None
    p = PendulumParams(mc=plant_s.mc, m=plant_s.m, l=plant_s.l, g=plant_s.g)
    n_sub = plant_s.n_substeps
    h_ns = round(system.step_size * NS)
    n = n_steps if n_steps is not None else round(system.stop_time * NS) // h_ns
    h = h_ns / NS

    def gen(s: ReferenceGeneratorSlave, t: float) -> tuple[np.ndarray, ...]:
        return sinusoid(t, s.offset, s.amplitude, s.omega, s.phase)

    x = np.array([plant_s.angle0, plant_s.angular_velocity0])
    out = {k: np.zeros(n + 1) for k in ("time", "plant.angle", "plant.angular_velocity",
                                         "controller.u[1]", "controller.e[1]")}
    r = gen(ref_s, 0.0)
    d = gen(dist_s, 0.0)
    c = ctrl.control(r[0][:1].copy(), r[1][:1].copy(), r[2][:1].copy(), x[:1].copy(), x[1:].copy())

    def store(k: int, t: float) -> None:
        out["time"][k] = t
        out["plant.angle"][k] = x[0]
        out["plant.angular_velocity"][k] = x[1]
        out["controller.u[1]"][k] = c.u[0]
        out["controller.e[1]"][k] = c.e[0]

    store(0, 0.0)
    for k in range(n):
        t = (k * h_ns) / NS
        x = integrate(x, c.u[0], d[0][0], h, n_sub, p)
        t1 = t + h
        r = gen(ref_s, t1)
        d = gen(dist_s, t1)
        ctrl.adapt(h)
        c = ctrl.control(r[0][:1].copy(), r[1][:1].copy(), r[2][:1].copy(),
                         x[:1].copy(), x[1:].copy())
        store(k + 1, ((k + 1) * h_ns) / NS)
    return out
