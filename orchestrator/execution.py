"""Fixed-step execution of a system: lifecycle, schedule and data exchange.

Lifecycle: instantiate -> setup experiment -> initialization mode (parameter sets,
start values, initial outputs propagated in dependency order, then every connected input
set from its source's initial value) -> ``step()`` /
``step_until(t)`` -> terminate -> free.

Time is kept in integer nanoseconds; component ``i`` steps every ``decimation_i``
base steps with step ``decimation_i * h``.

Gauss-Seidel order
------------------
An edge A -> B exists when a connection ends at an input of B that has direct
feedthrough to an output of B (declared in B's ``ModelStructure/Outputs``). The
components are sorted topologically over these edges; among the components that are
free to go, those without any direct feedthrough go first (plants, which have inputs,
before pure sources such as generators, so that a plant holds the values its sources
had at ``t`` over ``[t, t + h]``), then declaration order. Within a base step, a
component reads the outputs of components already stepped in this base step (values
at ``t + h``) and of the others (values at ``t``). A cycle of feedthrough edges is an algebraic loop and an error.

Jacobi: every component reads the outputs as they were at ``t``.

Stepping loop
-------------
:meth:`Execution.step_until` runs stretches of base steps in C (``_stepper.c``, built with
the package) when every component is an FMI 2.0 FMU connected by Real variables only; the C
loop makes the FMI calls the Python loop makes, in the same order and with the same
arguments, so the results are the same bit for bit. A stretch ends where an observer or a
manipulator asks to be called (see :class:`Observer`), after at most
:data:`MAX_STRETCH` steps, or at the first call above ``fmi2Warning``, which the Python side
then handles as its own loop does. ``Execution(..., stepping="python")`` forces the Python
loop; without the compiled module (a build without a C compiler) it is used throughout.
"""

from __future__ import annotations

import ctypes
import logging
import math
import time as _time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from . import scratch
from .algorithm import Schedule, schedule_order
from .binding import BoundSystem, bind
from .errors import AlgebraicLoopError, ConfigurationError, FMUError, SystemStructureError
from .fmu import DiscretePort, FmuImage, FmuInstance, RealPort, StringTable
from .fmu3 import new_instance
from .structure import SystemStructure
from .views import ExecutionView, InputModifier

try:  # the master's loop in C (an optional extension module; the Python loop otherwise)
    from . import _stepper
except ImportError:  # pragma: no cover - a build without a C compiler
    _stepper = None

__all__ = ["Execution", "Manipulator", "Observer", "RunResult", "SystemState", "NS", "MAX_STRETCH", "to_ns",
           "schedule_order"]

logger = logging.getLogger(__name__)

#: output types the value vector holds (as float64) and the discrete port kind of each
_SLOT_TYPES = ("Real", "Integer", "Enumeration", "Boolean", "String")
_PORT_KIND = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean", "String": "String"}
#: the port kinds of the values that are not Real (each read or written in one FMI call)
_DISCRETE_KINDS = ("Integer", "Boolean", "String")

#: largest per-step schedule table kept (steps of the period x components)
_MAX_SCHEDULE_ENTRIES = 1_000_000
NS = 1_000_000_000
#: largest start, stop or step time accepted, s (about 285 years: integer nanoseconds stay
#: exact in a float's 53 bits up to about 9e6 s; beyond that whole steps are still exact)
MAX_TIME_S = 9e9
#: most base steps the C loop makes in one call (Python then looks at interrupts and progress)
MAX_STRETCH = 1000
#: the C loop's call codes, as the Python loop names them
_CALLS = ("fmi2SetReal", "fmi2DoStep", "fmi2GetReal")


def to_ns(seconds: float, what: str) -> int:
    """Seconds to integer nanoseconds, rejecting values that are not whole nanoseconds."""
    if not np.isfinite(seconds):
        raise ConfigurationError(f"{what} = {seconds!r} is not finite")
    if abs(seconds) > MAX_TIME_S:
        raise ConfigurationError(f"{what} {seconds:g} s is too long: above the largest accepted time "
                                 f"{MAX_TIME_S:g} s (time is counted in integer nanoseconds)")
    ns = round(seconds * NS)
    if abs(ns - seconds * NS) > 1e-3:
        raise ConfigurationError(f"{what} = {seconds!r} s is not a whole number of nanoseconds")
    return int(ns)


class Observer(Protocol):
    """Receives the values after initialization and after every base step, through a
    read-only :class:`~.views.ExecutionView`.

    An observer that needs only some steps may say so with a method
    ``next_step(step_index) -> int``: the first step index after ``step_index`` whose
    values it must see (a recorder: the next multiple of its decimation). :meth:`observe`
    is then called at least at those steps, possibly at others, and the steps between run
    without Python in between (see the module's "Stepping loop"). Without the method it is
    called after every step.
    """

    def start(self, execution: ExecutionView) -> None: ...

    def observe(self, t_ns: int, step_index: int, execution: ExecutionView) -> None: ...

    def finish(self, execution: ExecutionView, error: BaseException | None) -> None: ...


class Manipulator(Protocol):
    """Changes inputs between steps (a scenario), through an :class:`~.views.InputModifier`.

    As for :class:`Observer`, an optional ``next_step(step_index) -> int`` names the first
    step after ``step_index`` before which :meth:`before_step` must be called (a scenario:
    its next event's step); without it, it is called before every step.
    """

    def start(self, execution: InputModifier) -> None: ...

    def before_step(self, execution: InputModifier) -> None: ...


@dataclass
class _Link:
    """Data of one connection, resolved to array positions."""

    src_slot: int
    factor: float
    offset: float


@dataclass
class _Comp:
    name: str
    inst: FmuInstance
    decimation: int
    inputs: RealPort | None = None
    input_links: list[_Link] = field(default_factory=list)
    outputs: RealPort | None = None  # outputs feeding a connection: read after every step
    out_slots: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    cold: RealPort | None = None  # the other outputs: read when someone looks (values, get)
    cold_slots: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    stale: bool = False
    has_cold: bool = False
    discrete_in: list[tuple[DiscretePort, np.ndarray]] = field(default_factory=list)  # (port, source slots)
    discrete_out: list[tuple[DiscretePort, np.ndarray]] = field(default_factory=list)  # (port, own slots)
    cold_discrete: list[tuple[DiscretePort, np.ndarray]] = field(default_factory=list)  # not connected
    handle: Any = None  # fmi2Component, fixed from instantiation on
    do_step_fn: Any = None
    h_comm: float = 0.0  # communication step, s
    feedthrough: bool = False
    src_idx: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    factors: np.ndarray = field(default_factory=lambda: np.zeros(0))
    offsets: np.ndarray = field(default_factory=lambda: np.zeros(0))
    manipulated: bool = False
    plain: bool = True  # every input connection has factor 1 and offset 0
    bias: np.ndarray = field(default_factory=lambda: np.zeros(0))
    override: np.ndarray = field(default_factory=lambda: np.zeros(0))
    override_mask: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))


@dataclass
class SystemState:
    """A saved state of a whole execution (opaque FMU states plus the master's clock)."""

    fmu_states: dict[str, Any]
    t_ns: int
    step_index: int
    values: np.ndarray


@dataclass
class RunResult:
    """Summary of a finished (or failed) run."""

    steps: int
    stop_time: float
    wall_time: float
    error: BaseException | None = None

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        return self.stop_time / self.wall_time if self.wall_time > 0 else float("inf")


def _apply_manipulation(action: str, j: int, value: float, override: np.ndarray, bias: np.ndarray,
                        mask: np.ndarray) -> None:
    """Input ``j`` of a port: ``override`` (replace its value), ``bias`` (add to it) or ``reset``."""
    if action == "override":
        override[j] = value
        mask[j] = True
    elif action == "bias":
        bias[j] = value
    elif action == "reset":
        bias[j] = 0.0
        mask[j] = False
    else:
        raise SystemStructureError(f"unknown manipulation {action!r}")


class Execution:
    """A running system.

    Parameters
    ----------
    system : SystemStructure or BoundSystem
        The system (bound to its FMUs at :meth:`initialize` if it is not yet, see
        :func:`~.binding.bind`).
    fmu_dir : Path
        Where FMUs named in the system by name are found (``<fmu_dir>/<Name>.fmu``).
    step_size, stop_time : float, optional
        Override the system's default experiment.
    algorithm : {"gauss-seidel", "jacobi"}, optional
        Override the system's algorithm.
    parameter_overrides : dict, optional
        ``{"instance.variable": value}`` applied after the system's parameter sets.
    stepping : {"auto", "c", "python"}, optional
        The loop of :meth:`step_until` (see the module's "Stepping loop"): "auto" takes the
        C loop wherever it applies, "c" requires it (ConfigurationError if the system has a
        component it cannot step), "python" the Python loop.
    """

    def __init__(
        self,
        system: SystemStructure | BoundSystem,
        fmu_dir: Path,
        *,
        step_size: float | None = None,
        stop_time: float | None = None,
        algorithm: str | None = None,
        parameter_overrides: dict[str, float] | None = None,
        init_tolerance: float | None = None,
        max_init_iterations: int = 100,
        stepping: str = "auto",
    ) -> None:
        if stepping not in ("auto", "c", "python"):
            raise ConfigurationError(f"stepping {stepping!r} is not 'auto', 'c' or 'python'")
        if stepping == "c" and _stepper is None:
            raise ConfigurationError("stepping 'c': the compiled stepping loop is not installed "
                                     "(the package was built without a C compiler)")
        self._stepping_wanted = stepping
        #: the loop :meth:`step_until` uses, set by :meth:`initialize`: "c" or "python"
        self.stepping = "python"
        self._plan: Any = None
        self._plan_keep: list[Any] = []
        self._snapshot = np.zeros(0)
        self._given = system
        self.bound: BoundSystem | None = system if isinstance(system, BoundSystem) else None
        system = system.system if isinstance(system, BoundSystem) else system
        self.system = system
        self.init_tolerance = init_tolerance
        self.max_init_iterations = max_init_iterations
        self.init_iterations = 0
        self.algorithm = algorithm or system.algorithm
        if self.algorithm not in ("gauss-seidel", "jacobi"):
            raise ConfigurationError(
                f"algorithm {self.algorithm!r} is not 'gauss-seidel' or 'jacobi'"
            )
        self.step_size = float(system.step_size if step_size is None else step_size)
        self.start_time = float(system.start_time)
        self.stop_time = float(system.stop_time if stop_time is None else stop_time)
        if step_size is None and self.step_size == 0.0:  # an SSD without a base step (plan says the same)
            raise ConfigurationError(f"system {system.name} names no base step; give one (--step)")
        if not (self.step_size > 0):
            raise ConfigurationError(f"step size must be > 0, got {self.step_size!r}")
        if not math.isfinite(self.start_time):
            raise ConfigurationError(f"start time must be finite, got {self.start_time!r}")
        if not (self.stop_time > self.start_time):
            what = "> 0" if self.start_time == 0 else f"> the start time {self.start_time:g} s"
            raise ConfigurationError(f"stop time must be {what}, got {self.stop_time!r}")
        self.h_ns = to_ns(self.step_size, "step size")
        self.start_ns = to_ns(self.start_time, "start time")
        self.stop_ns = to_ns(self.stop_time, "stop time")
        if self.h_ns <= 0:
            raise ConfigurationError(f"step size {self.step_size!r} s is below 1 ns")
        span = self.stop_ns - self.start_ns
        for comp in system.components.values():
            period = comp.decimation * self.h_ns
            if span % period:
                span_text = (f"stop time {self.stop_time:g} s" if not self.start_ns else
                             f"run from {self.start_time:g} s to {self.stop_time:g} s")
                raise ConfigurationError(
                    f"{span_text} is not a multiple of the step of "
                    f"{comp.name} ({comp.decimation} x {self.step_size:g} s)"
                )
        self.n_steps = span // self.h_ns
        self.fmu_dir = Path(fmu_dir)
        self.overrides = dict(parameter_overrides or {})
        self.t_ns = self.start_ns
        self.step_index = 0
        self.observers: list[Observer] = []
        self.manipulators: list[Manipulator] = []
        #: ``{"instance", "time"}`` once a component asked to end the simulation (the run
        #: then ends after that base step, without error)
        self.terminated_by: dict[str, Any] | None = None
        #: what observers see (read-only) and what manipulators may do (input manipulation)
        self.view = ExecutionView(self)
        self.modifier = InputModifier(self)
        self._images: dict[str, FmuImage] = {}
        self._comps: dict[str, _Comp] = {}
        self.order: list[str] = []
        #: the algorithm's schedule (order, decimation, connection timing), set by initialize()
        self.schedule: Schedule | None = None
        self.slot_names: list[str] = []
        self._values = np.zeros(0)
        #: the String values of the run (a String output's slot holds its index here)
        self.strings = StringTable()
        self._started = False
        self._closed = False

    # ------------------------------------------------------------------ setup
    def add_manipulator(self, manipulator: Manipulator) -> None:
        """Attach a manipulator (``start(modifier)``, ``before_step(modifier)``), e.g. a scenario."""
        self.manipulators.append(manipulator)

    def add_observer(self, observer: Observer) -> None:
        """Attach an observer (recording, progress) before :meth:`initialize`."""
        self.observers.append(observer)

    def slot(self, ref: str) -> int:
        """Index in :attr:`values` of the output ``instance.variable``."""
        try:
            return self._slot_index[ref]
        except KeyError:
            raise SystemStructureError(f"{ref!r} is not an output of the system") from None

    def output_names(self) -> list[str]:
        """Every output of every component, as ``instance.variable``."""
        return list(self.slot_names)

    def initialize(self) -> None:
        """Load, instantiate and initialize every component; propagate initial outputs."""
        self.bound = bind(self._given, self.fmu_dir)
        sys_ = self.system = self.bound.system  # whole-array connections made element by element
        images = self.bound.images
        self._images = images
        self._unique_images = self.bound.unique_images
        loops = self.init_tolerance is not None
        try:
            self.schedule = self.bound.schedule(self.algorithm, break_loops=loops)
        except AlgebraicLoopError as exc:
            raise AlgebraicLoopError(exc.variables, hint=(
                "solve it iteratively at initialization with an initialization tolerance "
                "(--init-tolerance); the run then breaks it with one step of delay")) from None
        self._loop_vars = list(self.schedule.loop_variables)
        self.order = list(self.schedule.order)
        feed = self.schedule.feedthrough
        # slots: every output of every component
        slot_names: list[str] = []
        for name in sys_.components:
            for vname, v in images[name].variables.items():
                if v.causality == "output" and v.type in _SLOT_TYPES:
                    slot_names.append(f"{name}.{vname}")
        self.slot_names = slot_names
        self.slot_types = [images[ref.partition(".")[0]].variables[ref.partition(".")[2]].type for ref in slot_names]
        self._slot_index = {n: i for i, n in enumerate(slot_names)}
        self._values = np.zeros(len(slot_names))
        for name, comp in sys_.components.items():
            inst = new_instance(name, images[name])
            self._comps[name] = _Comp(name, inst, comp.decimation, feedthrough=feed[name])
        sources = {x.source for x in sys_.connections}
        outs_of: dict[str, list[str]] = {name: [] for name in self._comps}
        for s in slot_names:
            inst_name, _, var = s.partition(".")
            outs_of[inst_name].append(var)
        links_of: dict[str, list[Any]] = {name: [] for name in self._comps}
        for x in sys_.connections:
            links_of[x.target_instance].append(x)
        for name, c in self._comps.items():
            variables = c.inst.image.variables
            outs = [o for o in outs_of[name] if variables[o].type == "Real"]
            # Integer, Enumeration, Boolean and String outputs: those feeding a connection read
            # after every step of the component, the others when someone looks (as Real ones)
            for kind in _DISCRETE_KINDS:
                for used, ports in ((True, c.discrete_out), (False, c.cold_discrete)):
                    names = [o for o in outs_of[name] if _PORT_KIND[variables[o].type] == kind
                             and (f"{name}.{o}" in sources) == used]
                    if names:
                        ports.append((c.inst.make_discrete_port(names, kind, f"component {name}", self.strings),
                                      np.array([self._slot_index[f"{name}.{o}"] for o in names], dtype=int)))
            hot = [o for o in outs if f"{name}.{o}" in sources]
            cold = [o for o in outs if f"{name}.{o}" not in sources]
            c.outputs = c.inst.make_real_port(hot, f"component {name}")
            c.out_slots = np.array([self._slot_index[f"{name}.{o}"] for o in hot], dtype=int)
            c.cold = c.inst.make_real_port(cold, f"component {name}")
            c.cold_slots = np.array([self._slot_index[f"{name}.{o}"] for o in cold], dtype=int)
            c.has_cold = bool(cold or c.cold_discrete)
            links = [x for x in links_of[name] if variables[x.target_variable].type == "Real"]
            for kind in _DISCRETE_KINDS:
                typed = [x for x in links_of[name] if _PORT_KIND.get(variables[x.target_variable].type) == kind]
                if typed:
                    c.discrete_in.append((c.inst.make_discrete_port([x.target_variable for x in typed], kind,
                                                                    f"component {name}", self.strings),
                                          np.array([self._slot_index[x.source] for x in typed], dtype=int)))
            c.inputs = c.inst.make_real_port([x.target_variable for x in links], f"component {name}")
            c.src_idx = np.array([self._slot_index[x.source] for x in links], dtype=int)
            c.factors = np.array([x.factor for x in links])
            c.offsets = np.array([x.offset for x in links])
            c.plain = bool(np.all(c.factors == 1.0) and np.all(c.offsets == 0.0))
        # lifecycle
        for c in self._comps.values():
            c.inst.instantiate()
        for c in self._comps.values():
            c.inst.setup_experiment(self.start_time, self.stop_time)
        for c in self._comps.values():
            c.inst.enter_initialization_mode()
        for name, comp in sys_.components.items():
            known = self._comps[name].inst.image.variables
            unknown = [] if comp.strict else [v for v in comp.parameters if v not in known]
            if unknown:  # an SSP parameter binding's names that match no variable are ignored
                logger.warning("system %s: %s has no variable %s; its parameter binding value is ignored",
                               sys_.name, name, ", ".join(unknown[:5]) + (", ..." if len(unknown) > 5 else ""))
            for var, value in comp.parameters.items():
                if var not in unknown:
                    self._comps[name].inst.set_start(var, value, f"system {sys_.name}: {name}")
        for ref, value in self.overrides.items():
            inst, _, var = ref.partition(".")
            if inst not in self._comps:
                raise SystemStructureError(
                    f"parameter override {ref}: unknown component {inst!r} "
                    f"(known: {sorted(self._comps)})"
                )
            self._comps[inst].inst.set_start(var, value, f"parameter override {ref}")
        # initial outputs in dependency order (the Gauss-Seidel order is one); with an
        # algebraic loop, Gauss-Seidel sweeps until the outputs change by <= tolerance
        init_order = self.schedule.init_order
        for it in range(self.max_init_iterations if loops else 1):
            before = self._values.copy()
            for name in init_order:
                c = self._comps[name]
                self._write_inputs(c, self._values)
                self._read_outputs(c)
            self.init_iterations = it + 1
            if loops and it > 0 and np.max(np.abs(self._values - before), initial=0.0) <= self.init_tolerance:
                break
        else:
            if loops:
                change = float(np.max(np.abs(self._values - before), initial=0.0))
                raise AlgebraicLoopError(
                    self._loop_vars or list(self.slot_names),
                    hint=f"initialization did not converge in {self.max_init_iterations} "
                    f"iterations (last change {change:.3g} > tolerance {self.init_tolerance:g})",
                )
        # every input holds its source's initial value when its FMU leaves initialization
        # mode: a component ordered before a source it has no feedthrough from was given
        # that source's slot before the source computed it (OMSimulator sets each input
        # once, after its source, before fmi2ExitInitializationMode)
        for name in init_order:
            self._write_inputs(self._comps[name], self._values)
        for name in init_order:
            self._comps[name].inst.exit_initialization_mode()
        for name in init_order:
            self._read_outputs(self._comps[name])
        self.sync()
        period = self.schedule.period
        ordered = [self._comps[name] for name in self.order]
        # one list of due components per step of the period, unless that table would be
        # large (decimations whose least common multiple is huge): then computed per step
        self._schedule: list[list[_Comp]] | None = None
        if period * len(ordered) <= _MAX_SCHEDULE_ENTRIES:
            self._schedule = [[self._comps[n] for n in self.schedule.due(k)] for k in range(period)]
        self._ordered = ordered
        for c in self._comps.values():
            c.handle = c.inst.handle
            c.do_step_fn = c.inst.do_step_fn
            c.h_comm = c.decimation * self.h_ns / NS
        self._started = True
        self.stepping = self._choose_stepping()
        for m in self.manipulators:
            m.start(self.modifier)
        for obs in self.observers:
            obs.start(self.view)
        for obs in self.observers:
            obs.observe(self.t_ns, 0, self.view)

    # ------------------------------------------------------------------ stepping
    @staticmethod
    def _gather_inputs(c: _Comp, source: np.ndarray) -> None:
        """Connected values (times factor, plus offset, manipulated) straight into the
        input port's ctypes buffer; the caller sets them."""
        buf = c.inputs.values
        np.take(source, c.src_idx, out=buf)
        if not c.plain:
            buf *= c.factors
            buf += c.offsets
        if c.manipulated:
            buf[:] = np.where(c.override_mask, c.override, buf) + c.bias

    def _write_inputs(self, c: _Comp, source: np.ndarray) -> None:
        if c.inputs is not None and c.inputs.n:
            self._gather_inputs(c, source)
            c.inputs.write()
        for port, src in c.discrete_in:
            port.write(source[src])

    # ------------------------------------------------------------------ manipulation
    def _input_slot(self, ref: str) -> tuple[_Comp, int]:
        inst, _, var = ref.partition(".")
        if inst not in self._comps:
            raise SystemStructureError(f"scenario: unknown component {inst!r} (known: {sorted(self._comps)})")
        c = self._comps[inst]
        v = c.inst.image.variable(var, f"scenario event on {ref}")
        if v.causality != "input" or v.type not in ("Real", "Integer", "Enumeration", "Boolean"):
            raise SystemStructureError(f"scenario event on {ref}: only Real, Integer, Enumeration and Boolean "
                                       "inputs can be manipulated")
        if v.type != "Real":
            return c, -1
        names = c.inputs.names if c.inputs is not None else []
        if var not in names:
            # an unconnected input: give it a constant source so that it can be manipulated
            start = float(v.start) if v.start is not None else 0.0
            self._extend_inputs(c, var, start)
            names = c.inputs.names
        return c, names.index(var)

    def _ports_changed(self) -> None:
        """A port or a manipulation changed: the C loop's plan is rebuilt (and its use
        decided again) before the next stretch."""
        self._plan = None
        if self._started:
            self.stepping = self._choose_stepping()

    def _extend_inputs(self, c: _Comp, var: str, start: float) -> None:
        self._ports_changed()
        names = [*(c.inputs.names if c.inputs else []), var]
        c.inputs = c.inst.make_real_port(names, f"component {c.name}")
        # a constant source: slot -1 of an extended value vector is not available, so the
        # input is fed by factor 0 and offset = its start value
        c.src_idx = np.append(c.src_idx, 0).astype(int)
        c.factors = np.append(c.factors, 0.0)
        c.offsets = np.append(c.offsets, start)
        c.plain = False
        for arr in ("bias", "override"):
            setattr(c, arr, np.append(getattr(c, arr), 0.0) if getattr(c, arr).size else np.zeros(len(names)))
        c.override_mask = (np.append(c.override_mask, False) if c.override_mask.size
                           else np.zeros(len(names), dtype=bool))

    def check_manipulable(self, ref: str) -> None:
        """Raise SystemStructureError unless ``ref`` is an input of a component that events can change."""
        self._input_slot(ref)

    def _discrete_input(self, c: _Comp, var: str) -> tuple[DiscretePort, int]:
        """The port and position of an Integer, Enumeration or Boolean input; an unconnected
        one gets a port of its own, held at its start value."""
        for port, _ in c.discrete_in:
            if var in port.names:
                port.manipulation()
                return port, port.names.index(var)
        v = c.inst.image.variables[var]
        port = c.inst.make_discrete_port([var], _PORT_KIND[v.type], f"component {c.name}")
        start = str(v.start).lower() if v.start is not None else "0"
        port.fixed[0] = True
        port.fixed_value[0] = 1.0 if start == "true" else 0.0 if start == "false" else float(start)
        port.manipulation()
        c.discrete_in.append((port, np.zeros(1, dtype=int)))
        self._ports_changed()
        return port, 0

    def _manipulate_discrete(self, c: _Comp, ref: str, action: str, value: float) -> None:
        var = ref.partition(".")[2]
        kind = c.inst.image.variables[var].type
        port, j = self._discrete_input(c, var)
        if action in ("override", "bias") and not float(value).is_integer():
            raise SystemStructureError(f"scenario event on {ref}: {kind} input needs a whole number, got {value!r}")
        if action == "override" and kind == "Boolean" and value not in (0, 1):
            raise SystemStructureError(f"scenario event on {ref}: Boolean input takes 0 or 1, got {value!r}")
        if action == "bias" and kind == "Boolean":
            raise SystemStructureError(f"scenario event on {ref}: a Boolean input cannot be biased")
        _apply_manipulation(action, j, value, port.override, port.bias, port.mask)

    def manipulate(self, ref: str, action: str, value: float = 0.0) -> None:
        """Apply ``override``/``bias``/``reset`` to an input from the next step on (Real,
        Integer, Enumeration or Boolean; a Boolean takes 0/1 and no bias)."""
        c, j = self._input_slot(ref)
        if j < 0:
            self._manipulate_discrete(c, ref, action, value)
        else:
            n = c.inputs.n
            if c.bias.size != n:
                c.bias = np.zeros(n)
                c.override = np.zeros(n)
                c.override_mask = np.zeros(n, dtype=bool)
            _apply_manipulation(action, j, value, c.override, c.bias, c.override_mask)
            c.manipulated = bool(np.any(c.override_mask) or np.any(c.bias))
            self._ports_changed()
        logger.info("t = %.9g s: %s %s %g", self.time, action, ref, value)

    def _read_outputs(self, c: _Comp) -> None:
        if c.outputs is not None and c.outputs.n:
            self._values[c.out_slots] = c.outputs.read()
        for port, slots in c.discrete_out:
            self._values[slots] = port.read()
        c.stale = c.has_cold

    def _read_cold(self, c: _Comp) -> None:
        if c.cold is not None and c.cold.n:
            self._values[c.cold_slots] = c.cold.read()
        for port, slots in c.cold_discrete:
            self._values[slots] = port.read()
        c.stale = False

    def sync(self) -> None:
        """Read the outputs no connection uses (recorded, metrics) of the components that
        stepped since the last look; :attr:`values` and :meth:`get` call it."""
        if self._closed:
            return  # the instances are gone; close() synced what it could
        if self.stepping == "c" and self._plan is not None:
            stale = [i for i, c in enumerate(self._ordered) if c.stale and not c.cold_discrete]
            if stale:  # in one call of the C loop's module, as _read_cold would
                pos, status = _stepper.read_cold(self._plan, self._values.ctypes.data, stale)
                for i in stale[:pos if pos >= 0 else len(stale)]:
                    self._ordered[i].stale = False
                if pos >= 0:
                    self._ordered[stale[pos]].inst.status_error("fmi2GetReal", status)
        for c in self._comps.values():
            if c.stale:
                self._read_cold(c)

    @property
    def values(self) -> np.ndarray:
        """Current value of every output, in :attr:`slot_names` order (n_slots,): Real,
        Integer, Enumeration and Boolean (0/1) as they are, a String as its index in
        :attr:`strings`."""
        self.sync()
        return self._values

    def _step_gauss_seidel(self, due: list[_Comp], t: float) -> None:
        """One Gauss-Seidel sweep: per component gather inputs, set, step, get; written
        out on the ctypes functions (this loop is the master's whole per-step cost)."""
        values = self._values
        for c in due:
            inst = c.inst
            if inst.fatal:
                inst.check_usable("fmi2DoStep")
            inst.time = t
            handle = c.handle
            function = "fmi2SetReal"
            try:
                ip = c.inputs
                if ip is not None and ip.n:
                    self._gather_inputs(c, values)
                    status = ip.set_fn(handle, ip.vr, ip.n, ip.buf)
                    if status > 1:
                        inst.status_error(function, status)
                if c.discrete_in:  # Integer, Boolean, String inputs (none on the Real-only fast path)
                    for port, src in c.discrete_in:
                        port.write(values[src])
                function = "fmi2DoStep"
                status = c.do_step_fn(handle, t, c.h_comm, 1)
                if status > 1:
                    self._refused_step(c, status, t)
                op = c.outputs
                if op is not None and op.n:
                    function = "fmi2GetReal"
                    status = op.get_fn(handle, op.vr, op.n, op.buf)
                    if status > 1:
                        inst.status_error(function, status)
                    values[c.out_slots] = op.values
                if c.discrete_out:
                    for port, slots in c.discrete_out:
                        values[slots] = port.read()
            except OSError as exc:  # an access violation inside the FMU
                inst.access_violation(function, exc)
            c.stale = c.has_cold

    # ------------------------------------------------------------------ the C loop
    def _c_obstacle(self) -> str | None:
        """Why the C loop cannot step this system (None: it can)."""
        if self._schedule is None:
            return "the schedule's period is too long to tabulate"
        for c in self._ordered:
            if type(c.inst) is not FmuInstance:
                return f"{c.name} is not an FMI 2.0 co-simulation instance"
            if c.discrete_in or c.discrete_out:
                return f"{c.name} has Integer, Boolean or String connections"
        return None

    def _choose_stepping(self) -> str:
        if self._stepping_wanted == "python":
            return "python"
        obstacle = "the compiled stepping loop is not installed" if _stepper is None else self._c_obstacle()
        if obstacle is None:
            return "c"
        if self._stepping_wanted == "c":
            raise ConfigurationError(f"stepping 'c': {obstacle}")
        logger.debug("stepping in Python: %s", obstacle)
        return "python"

    def _make_plan(self) -> Any:
        """The C loop's plan: per component its handle, FMI functions and port arrays (the
        arrays are kept in :attr:`_plan_keep` while the plan lives)."""
        keep: list[Any] = []

        def address(arr: np.ndarray, dtype: Any) -> int:
            a = np.ascontiguousarray(arr, dtype=dtype)
            keep.append(a)
            return a.ctypes.data

        def fn(f: Any) -> int:
            return ctypes.cast(f, ctypes.c_void_p).value

        rows = []
        for c in self._ordered:
            ip, op, cp = c.inputs, c.outputs, c.cold
            n_in = ip.n if ip is not None else 0
            n_out = op.n if op is not None else 0
            n_cold = cp.n if cp is not None else 0
            handle = c.handle.value if isinstance(c.handle, ctypes.c_void_p) else int(c.handle)
            manipulated = bool(n_in and c.manipulated)
            rows.append((
                handle, fn(ip.set_fn) if n_in else None,
                fn((op if n_out else cp).get_fn) if n_out or n_cold else None, fn(c.do_step_fn),
                float(c.h_comm), n_in,
                ctypes.addressof(ip.vr) if n_in else None, ctypes.addressof(ip.buf) if n_in else None,
                address(c.src_idx, np.int64) if n_in else None,
                address(c.factors, np.float64) if n_in and not c.plain else None,
                address(c.offsets, np.float64) if n_in and not c.plain else None,
                bool(c.plain), manipulated,
                address(c.override, np.float64) if manipulated else None,
                address(c.override_mask, np.uint8) if manipulated else None,
                address(c.bias, np.float64) if manipulated else None,
                n_out, ctypes.addressof(op.vr) if n_out else None, ctypes.addressof(op.buf) if n_out else None,
                address(c.out_slots, np.int64) if n_out else None,
                n_cold, ctypes.addressof(cp.vr) if n_cold else None, ctypes.addressof(cp.buf) if n_cold else None,
                address(c.cold_slots, np.int64) if n_cold else None,
            ))
        index = {c.name: i for i, c in enumerate(self._ordered)}
        schedule = [[index[c.name] for c in due] for due in self._schedule]
        plan = _stepper.make_plan(rows, schedule)
        self._plan_keep = keep
        if self.algorithm == "jacobi":
            self._snapshot = np.zeros_like(self._values)
        return plan

    def _stretch_end(self, n: int, target: int) -> int:
        """The step index the C loop may run to from step ``n``: no observer or manipulator
        needs Python before it."""
        end = min(target, n + MAX_STRETCH)
        for hook in (*self.manipulators, *self.observers):
            nxt = getattr(hook, "next_step", None)
            end = min(end, nxt(n) if nxt is not None else n + 1)
        return max(end, n + 1)

    def _step_stretch(self, target: int) -> None:
        """Base steps from :attr:`step_index` up to at most ``target``, in C (see the module's
        "Stepping loop"); observers see the last one."""
        for m in self.manipulators:
            m.before_step(self.modifier)
        n = self.step_index
        end = self._stretch_end(n, target)
        for c in self._ordered:
            if c.inst.fatal:
                c.inst.check_usable("fmi2DoStep")
        if self._plan is None:
            self._plan = self._make_plan()
        jacobi = self.algorithm == "jacobi"
        done, pos, call, status = _stepper.run(
            self._plan, self._values.ctypes.data, self._snapshot.ctypes.data if jacobi else None,
            self.start_ns, self.h_ns, n, end - n, jacobi)
        last = n + done if pos >= 0 else n + done - 1  # the last step begun
        for c in self._ordered:  # a component steps at the multiples of its decimation
            k = last - last % c.decimation
            if k >= n:
                c.inst.time = (self.start_ns + k * self.h_ns) / NS
                c.stale = c.has_cold
        self.step_index = n + done
        self.t_ns = self.start_ns + self.step_index * self.h_ns
        if pos >= 0:  # the step begun at step_index stopped at a call: Python raises or finishes it
            self._finish_refused(pos, call, status)
            self.step_index += 1
            self.t_ns = self.start_ns + self.step_index * self.h_ns
        for obs in self.observers:
            obs.observe(self.t_ns, self.step_index, self.view)

    def _finish_refused(self, pos: int, call: int, status: int) -> None:
        """A call of the C loop above ``fmi2Warning`` at position ``pos`` of the current
        step's due list: raise as the Python loop would, or, when a step was refused because
        its FMU asks to end the simulation, make the rest of the step in Python."""
        t = self.t_ns / NS
        due = self._schedule[self.step_index % len(self._schedule)]
        c = due[pos]
        if call != 1:
            c.inst.status_error(_CALLS[call], status)
        self._refused_step(c, status, t)
        if self.algorithm == "jacobi":
            self._do_steps(due[pos + 1:], t)
            for other in due:
                self._read_outputs(other)
        else:
            self._read_outputs(c)
            self._step_gauss_seidel(due[pos + 1:], t)

    def _do_steps(self, comps: list[_Comp], t: float) -> None:
        """``fmi2DoStep`` of each component at ``t`` (Jacobi: no data exchange between them)."""
        for c in comps:
            inst = c.inst
            inst.check_usable("fmi2DoStep")
            inst.time = t
            try:
                status = c.do_step_fn(c.handle, t, c.h_comm, 1)
            except OSError as exc:  # an access violation inside the FMU
                inst.access_violation("fmi2DoStep", exc)
            if status > 1:
                self._refused_step(c, status, t)

    def _refused_step(self, c: _Comp, status: int, t: float) -> None:
        """A ``fmi2DoStep`` above warning: the end of the simulation if the FMU asks for it
        (``fmi2Discard`` and ``fmi2GetBooleanStatus(fmi2Terminated)`` true, FMI 2.0
        section 4.2.3), else its error."""
        if status == 2 and c.inst.asks_to_terminate():
            if self.terminated_by is None:
                self.terminated_by = {"instance": c.name, "time": t + c.h_comm}
                logger.info("%s asks to end the simulation at t = %.9g s", c.name, t + c.h_comm)
            return
        c.inst.status_error("fmi2DoStep", status)

    def step(self) -> None:
        """Advance one base step."""
        if not self._started:
            raise ConfigurationError("initialize() must be called before step()")
        if self.terminated_by is not None:
            raise ConfigurationError(f"the run has ended: {self.terminated_by['instance']} asked to end the "
                                     f"simulation at t = {self.terminated_by['time']:.9g} s")
        if self.step_index >= self.n_steps:
            raise ConfigurationError("the run has reached its stop time")
        for m in self.manipulators:
            m.before_step(self.modifier)
        n = self.step_index
        t = self.t_ns / NS
        if self._schedule is not None:
            due = self._schedule[n % len(self._schedule)]
        else:
            due = [c for c in self._ordered if n % c.decimation == 0]
        if self.algorithm == "jacobi":
            snapshot = self._values.copy()
            for c in due:
                self._write_inputs(c, snapshot)
            self._do_steps(due, t)
            for c in due:
                self._read_outputs(c)
        else:
            self._step_gauss_seidel(due, t)
        self.step_index += 1
        self.t_ns = self.start_ns + self.step_index * self.h_ns
        for obs in self.observers:
            obs.observe(self.t_ns, self.step_index, self.view)

    def step_until(self, t_end: float, progress: Callable[[int], None] | None = None) -> None:
        """Step until the simulation time reaches ``t_end`` (rounded to whole base steps)."""
        target = min(self.n_steps, (to_ns(t_end, "end time") - self.start_ns) // self.h_ns)
        while self.step_index < target and self.terminated_by is None:
            if self.stepping == "c":
                self._step_stretch(target)
            else:
                self.step()
            if progress is not None:
                progress(self.step_index)

    def run(self, progress: Callable[[int], None] | None = None) -> RunResult:
        """Initialize (if needed), step to the stop time, terminate; observers always finish."""
        t0 = _time.perf_counter()
        error: BaseException | None = None
        try:
            if not self._started:
                self.initialize()
            self.step_until(self.stop_time, progress)
        except (FMUError, SystemStructureError, ConfigurationError, AlgebraicLoopError) as exc:
            error = exc
            if isinstance(exc, FMUError) and scratch.terminated():
                # a signal's KeyboardInterrupt raised inside an FMU's Python code: the runtime
                # hands it back with PyErr_SetInterrupt, which does nothing while SIGINT is
                # ignored (nohup, background jobs); the run was terminated, it did not fail
                error = KeyboardInterrupt(f"terminated ({scratch.termination_signal()})")
        except KeyboardInterrupt as exc:
            error = exc
        finally:
            for obs in self.observers:
                try:
                    obs.finish(self.view, error)
                except Exception:  # noqa: BLE001 - an observer must not mask the run's error
                    logger.exception("observer failed while finishing")
            self.close()
        wall = _time.perf_counter() - t0
        result = RunResult(self.step_index, self.t_ns / NS, wall, error)
        if error is not None and not isinstance(error, KeyboardInterrupt):
            raise error
        if isinstance(error, KeyboardInterrupt):
            raise error
        return result

    # ------------------------------------------------------------------ whole-system state
    def save_state(self) -> SystemState:
        """Save every component's FMU state (``fmi2GetFMUstate``) and the master's clock."""
        if not self._started:
            raise ConfigurationError("initialize() must be called before save_state()")
        states = {n: c.inst.get_state() for n, c in self._comps.items()}
        return SystemState(states, self.t_ns, self.step_index, self.values.copy())

    def restore_state(self, state: SystemState) -> None:
        """Restore a saved state (``fmi2SetFMUstate`` on every component); it stays valid."""
        for n, c in self._comps.items():
            c.inst.set_state(state.fmu_states[n])
        self.t_ns = state.t_ns
        self.step_index = state.step_index
        self._values[:] = state.values
        for c in self._comps.values():
            c.stale = False

    def free_state(self, state: SystemState) -> None:
        """Release a saved state (``fmi2FreeFMUstate``)."""
        self.free_fmu_states(state.fmu_states)

    def free_fmu_states(self, fmu_states: dict[str, Any]) -> None:
        """Release the components' FMU states of a saved state (no-op once closed)."""
        if not self._closed:
            for n, c in self._comps.items():
                if n in fmu_states:
                    c.inst.free_state(fmu_states[n])
        fmu_states.clear()

    # ------------------------------------------------------------------ access
    def get(self, ref: str) -> float | str:
        """Current value of an output ``instance.variable`` (a String output's text; the
        other types as a float: Integer and Enumeration whole, Boolean 0.0 or 1.0)."""
        i = self.slot(ref)
        if self.slot_types[i] == "String":
            return self.strings[self.values[i]]
        return float(self.values[i])

    def set_input(self, ref: str, value: float) -> None:
        """Set an (unconnected) input or tunable parameter of a component now."""
        inst, _, var = ref.partition(".")
        if inst not in self._comps:
            raise SystemStructureError(f"unknown component {inst!r}")
        self._comps[inst].inst.set_start(var, value, f"set {ref}")

    @property
    def time(self) -> float:
        """Current simulation time, s."""
        return self.t_ns / NS

    def describe(self, refs: Iterable[str]) -> dict[str, dict[str, str | None]]:
        """Unit and description of variables ``instance.variable`` (from the model descriptions;
        unit None for a variable that declares none, neither itself nor by its declared type)."""
        out: dict[str, dict[str, str | None]] = {}
        for ref in refs:
            inst, _, var = ref.partition(".")
            comp = self._comps.get(inst)
            v = comp.inst.image.variables.get(var) if comp is not None else None
            if v is None:
                out[ref] = {"unit": None, "description": "", "type": ""}
                continue
            declared = getattr(v, "declaredType", None)
            unit = v.unit or (declared.unit if declared is not None else None) or None
            out[ref] = {"unit": unit, "description": v.description or "", "type": v.type}
        return out

    def instances(self) -> Iterable[FmuInstance]:
        return (c.inst for c in self._comps.values())

    def close(self) -> None:
        """Terminate and free every instance and remove the extracted FMUs."""
        if self._closed:
            return
        for c in self._comps.values():  # final values of the outputs no connection reads
            if c.stale and not (c.inst.fatal or c.inst.errored):
                try:
                    self._read_cold(c)
                except FMUError as exc:
                    logger.debug("%s: final outputs not read: %s", c.name, exc)
        self._closed = True
        for c in self._comps.values():
            try:
                c.inst.terminate()
            except FMUError as exc:
                logger.warning("%s", exc)
            try:
                c.inst.free()
            except OSError as exc:  # pragma: no cover
                logger.warning("%s: freeing failed: %s", c.name, exc)
        for img in getattr(self, "_unique_images", []):
            img.cleanup()

    def metadata(self) -> dict[str, Any]:
        """What ``run.json`` records about the execution."""
        return {
            "algorithm": self.algorithm,
            "step_size": self.step_size,
            "start_time": self.start_time,
            "stop_time": self.stop_time,
            "order": self.order,
            "decimation": {n: c.decimation for n, c in self._comps.items()},
            "fmus": {
                n: {"path": str(self._images[n].path), "guid": self._images[n].md.guid}
                for n in self._comps
            } if self._images else {},
            "parameter_overrides": self.overrides,
            "init_iterations": self.init_iterations,
            "init_tolerance": self.init_tolerance,
            "terminated_by": self.terminated_by,
        }


def default_fmu_dir() -> Path:
    """``build/fmus`` of the project."""
    return Path(__file__).resolve().parent.parent / "build" / "fmus"


__all__ += ["default_fmu_dir"]
