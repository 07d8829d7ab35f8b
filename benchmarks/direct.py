"""The monolithic limit of any scenario: the same model classes in one process, no FMI.

:func:`run_direct` instantiates each component's slave class (``fmus/<folder>/model.py``)
directly, sets its parameters, and steps the system with the orchestrator's own
schedule (Gauss-Seidel order from :func:`orchestrator.execution.schedule_order`,
decimation, connection factors and offsets), calling the slaves' Python methods the
way the FMU runtime does, but without the runtime, the FMI calls and the master's
buffers: while stepping, inputs are written into and outputs read from the slaves'
attributes directly (the places :meth:`FuzzySlave.fmi_fast_access` names, which the
runtime also writes and reads directly), ``do_step`` is called as the runtime calls it.
What remains is the cost of the models themselves: :attr:`DirectRun.model_time` sums the
time spent inside the slaves' ``do_step`` alone (the limit no master can beat: no FMI, no
data exchange); the co-simulation's distance to it is the cost of FMI and orchestration.
The trajectories equal the co-simulation's bit for bit (tested), so the comparison is like
for like.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["DirectRun", "run_direct"]


class DirectRun:
    """A system assembled from slave instances; :meth:`run` steps it to the stop time."""

    def __init__(self, system: Any, fmu_dir: Path, overrides: dict[str, float] | None = None,
                 stop: float | None = None, classes: dict[str, type] | None = None) -> None:
        from fuzzycosim.fmus.builder import discover_sources
        from fuzzycosim.orchestrator.execution import schedule_order
        from fuzzycosim.orchestrator.fmu import load_image

        classes = {**{s.name: s.cls for s in discover_sources()}, **(classes or {})}
        images = {n: load_image(Path(fmu_dir) / f"{c.fmu}.fmu") for n, c in system.components.items()}
        self.order, _ = schedule_order(system, images)
        self.system = system
        self.h = system.step_size
        self.n_steps = round((stop if stop is not None else system.stop_time) / self.h)
        overrides = dict(overrides or {})
        self.slaves: dict[str, Any] = {}
        self.vr: dict[str, dict[str, int]] = {}
        for name, comp in system.components.items():
            sl = classes[comp.fmu](instance_name=name, resources=None, visible=False)
            self.slaves[name] = sl
            self.vr[name] = {m.name: m.vr for m in sl.meta}
            params = dict(comp.parameters)
            params.update({k.partition(".")[2]: v for k, v in overrides.items() if k.partition(".")[0] == name})
            sl.setup_experiment(0.0)
            sl.enter_initialization_mode()
            if params:
                sl.set_real([self.vr[name][k] for k in params], [float(v) for v in params.values()])
        # wiring: the outputs each component feeds, and per target the (source, index, factor, offset)
        self.out_vrs: dict[str, list[int]] = {n: [] for n in system.components}
        for x in system.connections:
            vr = self.vr[x.source_instance][x.source_variable]
            if vr not in self.out_vrs[x.source_instance]:
                self.out_vrs[x.source_instance].append(vr)
        self.inputs: dict[str, tuple[list[int], list[tuple[str, int, float, float]]]] = {}
        for name in system.components:
            links = [x for x in system.connections if x.target_instance == name]
            self.inputs[name] = ([self.vr[name][x.target_variable] for x in links],
                                 [(x.source_instance,
                                   self.out_vrs[x.source_instance].index(self.vr[x.source_instance][x.source_variable]),
                                   x.factor, x.offset) for x in links])
        self.decimation = {n: c.decimation for n, c in system.components.items()}
        self.outputs: dict[str, list[float]] = {}
        # while stepping: per component, its outputs' and inputs' (attribute, flat index) and
        # the inputs' bounds, from each slave's fast-access table
        tables = {n: sl.fmi_fast_access() for n, sl in self.slaves.items()}
        self.out_at = {n: [self._place(tables[n], vr) for vr in self.out_vrs[n]] for n in system.components}
        self.in_at = {n: [self._place(tables[n], vr) for vr in self.inputs[n][0]] for n in system.components}
        self.in_bound = {n: [float(tables[n][vr][3]) if tables[n] is not None else -1.0
                             for vr in self.inputs[n][0]] for n in system.components}
        self.stepping = False
        #: seconds spent inside the slaves' ``do_step`` during the last :meth:`run`
        self.model_time = 0.0
        #: the same per component
        self.model_times: dict[str, float] = {}

    @staticmethod
    def _place(table: list[tuple[str, int, bool, float]] | None, vr: int) -> tuple[str, int]:
        attr, flat = table[vr][:2] if table is not None else ("", -2)
        return attr, flat

    @staticmethod
    def _get(sl: Any, attr: str, flat: int) -> float:
        return float(getattr(sl, attr)) if flat < 0 else getattr(sl, attr).item(flat)

    @staticmethod
    def _set(sl: Any, attr: str, flat: int, v: float) -> None:
        if flat < 0:
            setattr(sl, attr, v)
        else:
            a = getattr(sl, attr)
            if a.ndim == 1:
                a[flat] = v
            else:
                a.flat[flat] = v

    def _feed(self, name: str) -> None:
        vrs, links = self.inputs[name]
        if vrs:
            out = self.outputs
            values = [out[s][i] * f + o for s, i, f, o in links]
            sl = self.slaves[name]
            places = self.in_at[name]
            if self.stepping and all(flat >= -1 for _, flat in places):
                # as the FMU runtime writes directly: each value checked, a bad one makes
                # the next step check the inputs (FuzzySlave.fmi_fast_access)
                for (attr, flat), v, bound in zip(places, values, self.in_bound[name], strict=True):
                    self._set(sl, attr, flat, v)
                    if not (math.isfinite(v) and abs(v) <= bound):
                        sl._inputs_ok = False
            else:
                sl.set_real(vrs, values)

    def _read(self, name: str) -> None:
        if self.out_vrs[name]:
            sl = self.slaves[name]
            places = self.out_at[name]
            if self.stepping and all(flat >= -1 for _, flat in places):
                self.outputs[name] = [self._get(sl, attr, flat) for attr, flat in places]
            else:
                self.outputs[name] = sl.get_real(self.out_vrs[name])

    def run(self) -> float:
        """Initialize (in schedule order) and step to the stop time; return the wall time, s."""
        t0 = time.perf_counter()
        # as the orchestrator: outputs start at 0, then each component in dependency order
        self.outputs = {n: [0.0] * len(v) for n, v in self.out_vrs.items()}
        for name in self.order:
            self._feed(name)
            self._read(name)
        for name in self.order:
            self.slaves[name].exit_initialization_mode()
        self.stepping = True
        for name in self.order:
            self._read(name)
        period = int(np.lcm.reduce(list(self.decimation.values())))
        schedule = [[c for c in self.order if k % self.decimation[c] == 0] for k in range(period)]
        h = self.h
        h_ns = round(h * 1e9)  # time as the orchestrator computes it: integer nanoseconds
        clock = time.perf_counter
        inside = 0.0
        per = dict.fromkeys(self.slaves, 0.0)
        for n in range(self.n_steps):
            t = n * h_ns / 1e9
            for name in schedule[n % period]:
                self._feed(name)
                sl = self.slaves[name]
                t_in = clock()
                ok = sl.do_step(t, self.decimation[name] * h_ns / 1e9)
                dt = clock() - t_in
                inside += dt
                per[name] += dt
                if not ok:
                    raise RuntimeError(f"{name}: doStep failed at t = {t:g} s: "
                                       f"{[m.msg for m in sl.log_queue[-3:]]}")
                self._read(name)
                if sl.log_queue:
                    sl.log_queue.clear()
        self.model_time = inside
        self.model_times = per
        return time.perf_counter() - t0

    def get(self, ref: str) -> float:
        """Current value of ``instance.variable``."""
        inst, _, var = ref.partition(".")
        return float(self.slaves[inst].get_real([self.vr[inst][var]])[0])


def run_direct(system: Any, fmu_dir: Path, overrides: dict[str, float] | None = None,
               stop: float | None = None, classes: dict[str, type] | None = None) -> tuple[float, DirectRun]:
    """Build and run a :class:`DirectRun`; return its wall time (s) and the run.

    ``classes`` adds slave classes by FMU name to those under ``fmus/`` (the benchmark's
    NoOp)."""
    run = DirectRun(system, fmu_dir, overrides, stop, classes)
    return run.run(), run
