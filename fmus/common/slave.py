"""Base class of every FMU of the project: a thin, compliant layer over pythonfmu.

Lifecycle contract (the order a master calls, FMI 2.0 co-simulation)
--------------------------------------------------------------------
1. ``fmi2Instantiate`` constructs the class: variables are declared, defaults set.
2. ``fmi2SetupExperiment``, ``fmi2EnterInitializationMode``: parameters and input start
   values may be set; reading an output in this mode computes it from the current
   parameters and inputs (``initial="calculated"`` outputs, listed in InitialUnknowns).
3. ``fmi2ExitInitializationMode``: every parameter is validated. A non-finite or
   out-of-range parameter is logged with its name and the reason, and the call fails
   with ``fmi2Error`` (the FMU runtime reports any exception so, with its type, message
   and innermost frame); the instance can be freed and a new one instantiated.
   Then :meth:`FuzzySlave.setup` builds the internal state.
4. ``fmi2DoStep(t, h)``: inputs are checked first; a NaN, an infinity or a magnitude
   above the input's bound is logged and the step returns ``fmi2Discard`` with the
   state untouched. Otherwise :meth:`FuzzySlave.step` advances the model; an
   :class:`FmuStepError` raised there is logged and reported as ``fmi2Discard``.
5. ``fmi2GetFMUstate`` / ``fmi2SetFMUstate`` / serialization cover the registered
   variables and everything :meth:`FuzzySlave.internal_state` returns (adaptive
   parameters, integrator state, random generator state).
6. ``fmi2Reset`` re-creates the instance; ``fmi2Terminate`` ends it. Calls out of order
   (:class:`FmuCallError`) return ``fmi2Error``.
7. A step may set :attr:`FuzzySlave.stop_requested`; the master learns it from
   ``fmi2GetBooleanStatus(fmi2Terminated)``.

Every variable carries its unit, description, causality, variability and initial; the
builder writes the model description from this metadata (see ``fmus.builder``).

The same class is the slave of the FMI 3.0 build: the FMU runtime's FMI 3.0 layer calls
the same methods (``fmi3EnterInitializationMode`` does ``setup_experiment`` and
``enter_initialization_mode``); :meth:`FuzzySlave.fmi3_variables` groups the entries of
each declared vector or matrix into one FMI 3.0 array, and a step that sets
``stop_requested`` is ``fmi3OK`` with ``terminateSimulation``.
"""

from __future__ import annotations

import base64
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Initial, Fmi2Status

from fuzzycosim.controllers import jit
from fuzzycosim.controllers.linalg import max_abs

__all__ = [
    "FuzzySlave",
    "VariableMeta",
    "FmuParameterError",
    "FmuStepError",
    "FmuCallError",
    "Fmi3Variable",
    "FMI3_TYPES",
    "positive",
    "is_spd",
    "nonnegative",
    "at_least",
    "integer_range",
    "NO_UNIT",
]

Check = Callable[[float], "str | None"]

#: Largest magnitude any parameter may take; beyond it the value is taken as an error.
PARAMETER_BOUND = 1e12

#: The unit of a Real that has none of its own: a signal generator's command takes the
#: unit of whatever it feeds (an angle, a torque, a disturbance). The model description
#: then declares no unit, which hosts that check units (OMSimulator) connect to any unit;
#: ``"1"`` would declare a dimensionless quantity and refuse a connection to ``rad``.
NO_UNIT = ""


class FmuParameterError(ValueError):
    """A parameter is invalid; raised at the end of initialization."""


class FmuStepError(RuntimeError):
    """A step cannot be taken (bad input, numerical failure); reported as fmi2Discard."""


class FmuCallError(RuntimeError):
    """An FMI function called out of order or with invalid arguments (reported as fmi2Error)."""


def is_spd(a: np.ndarray) -> bool:
    """True if ``a`` is a symmetric positive definite matrix."""
    a = np.asarray(a, dtype=float)
    return bool(np.allclose(a, a.T) and np.all(np.linalg.eigvalsh(0.5 * (a + a.T)) > 0))


def positive(v: float) -> str | None:
    """Check that a parameter is > 0."""
    return None if v > 0 else "must be > 0"


def nonnegative(v: float) -> str | None:
    """Check that a parameter is >= 0."""
    return None if v >= 0 else "must be >= 0"


def at_least(bound: float) -> Check:
    """Return a check that a parameter is >= ``bound``."""

    def check(v: float) -> str | None:
        return None if v >= bound else f"must be >= {bound:g}"

    return check


def integer_range(lo: int, hi: int) -> Check:
    """Return a check that a parameter is an integer in ``[lo, hi]``."""

    def check(v: float) -> str | None:
        return None if lo <= v <= hi and float(v).is_integer() else f"must be an integer in [{lo}, {hi}]"

    return check


@dataclass
class VariableMeta:
    """What the builder needs to describe one scalar variable."""

    name: str
    vr: int
    kind: str  # "Real" or "Integer"
    causality: str  # "parameter", "input", "output"
    variability: str  # "fixed", "tunable", "continuous", "discrete"
    initial: str | None  # "exact", "calculated" or None (inputs)
    unit: str | None
    description: str
    start: float | int | None
    depends_on: tuple[str, ...] = ()
    init_depends_on: tuple[str, ...] = ()
    getter: Callable[[], Any] = field(default=lambda: 0.0, repr=False)
    check: Check | None = field(default=None, repr=False)
    bound: float = 1e9
    attr: str = ""  # attribute holding the value
    flat: int = -1  # index into the attribute's (C-ordered) array, -1 for a scalar attribute


#: FMI 3.0 type of each variable kind (``VariableMeta.kind``)
FMI3_TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}


@dataclass
class Fmi3Variable:
    """One FMI 3.0 variable: a scalar, or every entry of one declared vector or matrix.

    Its value reference is that of its first scalar entry (FMI 2.0 numbering), so the
    scalar value references ``vr .. vr + size - 1`` are its entries in row-major order.

    Attributes
    ----------
    name : str
        FMI 3.0 name: the attribute (``K``) for an array, the FMI 2.0 name for a scalar.
    vr : int
        Value reference (that of the first entry).
    shape : tuple of int
        ``()`` for a scalar, ``(n,)`` for a vector, ``(m, n)`` for a matrix.
    entries : list of VariableMeta
        The scalar variables, ``prod(shape)`` of them (one for a scalar), row-major.
    """

    name: str
    vr: int
    shape: tuple[int, ...]  # () for a scalar
    entries: list[VariableMeta]

    @property
    def size(self) -> int:
        """Number of scalar entries (1 for a scalar)."""
        return len(self.entries)

    @property
    def type(self) -> str:
        """FMI 3.0 type element name (``Float64``, ``Int32``, ...)."""
        return FMI3_TYPES[self.entries[0].kind]


def _encode(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return {
            "__ndarray__": base64.b64encode(np.ascontiguousarray(obj).tobytes()).decode("ascii"),
            "dtype": str(obj.dtype),
            "shape": list(obj.shape),
        }
    if isinstance(obj, dict):
        return {str(k): _encode(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_encode(v) for v in obj]
    if isinstance(obj, (np.floating,)):
        return float(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, float) and not math.isfinite(obj):
        return {"__float__": repr(obj)}
    return obj


def _decode(obj: Any) -> Any:
    if isinstance(obj, dict):
        if "__ndarray__" in obj:
            data = base64.b64decode(obj["__ndarray__"])
            return np.frombuffer(data, dtype=np.dtype(obj["dtype"])).reshape(obj["shape"]).copy()
        if "__float__" in obj:
            return float(obj["__float__"])
        return {k: _decode(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_decode(v) for v in obj]
    return obj


def _copy(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.copy()
    if isinstance(obj, dict):
        return {k: _copy(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_copy(v) for v in obj]
    return obj


def _structured(name: str, index: tuple[int, ...]) -> str:
    return f"{name}[{','.join(str(i + 1) for i in index)}]"


class FuzzySlave(Fmi2Slave):
    """Base class: declared variables with units, validation, complete FMU state.

    Subclasses set the class attributes and implement :meth:`declare`,
    :meth:`setup`, :meth:`step` and :meth:`compute_outputs`.

    Attributes
    ----------
    fmu_name : str
        Model name and model identifier of the FMU (``InvertedPendulum``).
    fmu_description : str
        One-line description written to the model description.
    default_stop, default_step : float
        ``DefaultExperiment`` stop time and step size, s.
    uses_kernels : bool
        The model runs compiled kernels (:mod:`controllers.jit`): without numba in the
        host's Python the instance says once in its log that it runs the pure-Python
        equations (slower).
    """

    uses_kernels: ClassVar[bool] = False
    fmu_name: ClassVar[str] = "FuzzySlave"
    fmu_description: ClassVar[str] = ""
    fmu_version: ClassVar[str] = "0.1.0"
    default_stop: ClassVar[float] = 10.0
    default_step: ClassVar[float] = 1e-3

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        #: prefix of the FMI functions the instance is driven through (``fmi2``, or ``fmi3``
        #: when the FMU runtime's FMI 3.0 layer created it): its log messages name them so
        self.fmi_api: str = str(kwargs.get("fmi_api", "fmi2"))
        self.modelName = self.fmu_name
        self.description = self.fmu_description
        self.meta: list[VariableMeta] = []
        self._getters: list[Callable[[], Any]] = []
        self._setters: list[Callable[[Any], None] | None] = []
        self._inputs: list[VariableMeta] = []
        self._initializing = False
        self._initialized = False
        self._terminated = False
        self._dirty = True
        self.start_time = 0.0
        #: set to True in :meth:`step` to ask the master to end the simulation there
        #: (``fmi2GetBooleanStatus(fmi2Terminated)`` reports it)
        self.stop_requested = False
        #: the inputs passed the check of :meth:`_bad_inputs` and have not been set through
        #: the Python path since (a setter clears it; the FMU runtime checks each value it
        #: writes directly and clears it when one fails, see :meth:`fmi_fast_access`)
        self._inputs_ok = False
        self.declare()
        if self.uses_kernels and not jit.ENABLED:
            self.log(f"{self.fmu_name} '{self.instance_name}': {jit.status()}", Fmi2Status.warning)

    # ------------------------------------------------------------------ declarations
    def _register(self, meta: VariableMeta, setter: Callable[[Any], None] | None) -> None:
        meta.vr = len(self.meta)
        causality = getattr(Fmi2Causality, meta.causality)
        variability = getattr(Fmi2Variability, meta.variability)
        initial = getattr(Fmi2Initial, meta.initial) if meta.initial else None
        cls = Real if meta.kind == "Real" else Integer
        var = cls(
            meta.name,
            causality=causality,
            variability=variability,
            initial=initial,
            description=meta.description,
            getter=meta.getter,
            setter=setter,
        )
        self.register_variable(var, nested=False)
        self.meta.append(meta)
        self._getters.append(meta.getter)
        self._setters.append(setter)
        if meta.causality == "input":
            self._inputs.append(meta)

    def _array_or_scalar(
        self,
        name: str,
        value: float | int | np.ndarray,
        kind: str,
    ) -> list[tuple[str, Callable[[], Any], Callable[[Any], None], int]]:
        """Store ``value`` as attribute ``name``; return (fmi name, getter, setter, flat index) per entry."""
        attr = name
        if np.ndim(value) == 0:
            setattr(self, attr, int(value) if kind == "Integer" else float(value))

            def getter(a: str = attr) -> Any:
                return getattr(self, a)

            def setter(v: Any, a: str = attr) -> None:
                setattr(self, a, int(v) if kind == "Integer" else float(v))
                self._dirty = True
                self._inputs_ok = False

            return [(name, getter, setter, -1)]
        arr = np.array(value, dtype=float)
        setattr(self, attr, arr)
        entries = []
        for flat, index in enumerate(np.ndindex(arr.shape)):

            def getter_i(a: str = attr, i: tuple[int, ...] = index) -> float:
                return float(getattr(self, a)[i])

            def setter_i(v: float, a: str = attr, i: tuple[int, ...] = index) -> None:
                getattr(self, a)[i] = v
                self._dirty = True
                self._inputs_ok = False

            entries.append((_structured(name, index), getter_i, setter_i, flat))
        return entries

    def parameter(
        self,
        name: str,
        value: float | int | np.ndarray,
        unit: str | None,
        description: str,
        *,
        check: Check | None = None,
        kind: str = "Real",
        tunable: bool = False,
    ) -> None:
        """Declare a parameter (scalar, vector or matrix; structured names ``K[1,1]``).

        Parameters
        ----------
        name : str
            Attribute and FMI base name.
        value : float, int or ndarray
            Default (start) value; arrays become ``name[i]`` / ``name[i,j]`` variables.
        unit : str or None
            Unit (``None`` for Integer parameters, :data:`NO_UNIT` for a Real without one).
        description : str
            One-line description (with the paper's symbol).
        check : callable, optional
            ``check(v) -> None | reason`` applied to every entry at initialization.
        """
        for fname, getter, setter, flat in self._array_or_scalar(name, value, kind):
            meta = VariableMeta(
                attr=name,
                flat=flat,
                name=fname,
                vr=-1,
                kind=kind,
                causality="parameter",
                variability="tunable" if tunable else "fixed",
                initial="exact",
                unit=unit if kind == "Real" else None,
                description=description,
                start=getter(),
                getter=getter,
                check=check,
            )
            self._register(meta, setter)

    def input(
        self,
        name: str,
        value: float | np.ndarray,
        unit: str,
        description: str,
        *,
        bound: float = 1e9,
    ) -> None:
        """Declare a continuous Real input (held over each step); ``bound`` is the largest accepted magnitude."""
        for fname, getter, setter, flat in self._array_or_scalar(name, value, "Real"):
            meta = VariableMeta(
                attr=name,
                flat=flat,
                name=fname,
                vr=-1,
                kind="Real",
                causality="input",
                variability="continuous",
                initial=None,
                unit=unit,
                description=description,
                start=getter(),
                getter=getter,
                bound=bound,
            )
            self._register(meta, setter)

    def output(
        self,
        name: str,
        value: float | np.ndarray,
        unit: str,
        description: str,
        *,
        depends_on: Sequence[str] = (),
        init_depends_on: Sequence[str] | None = None,
    ) -> None:
        """Declare a continuous Real output.

        Parameters
        ----------
        depends_on : sequence of str
            Inputs (FMI names) with direct feedthrough to this output; empty for a
            plant output (no direct feedthrough). Written to ``ModelStructure/Outputs``.
        init_depends_on : sequence of str, optional
            Variables the initial value depends on (``InitialUnknowns``); defaults to
            ``depends_on``.
        """
        for fname, getter, _setter, flat in self._array_or_scalar(name, value, "Real"):
            meta = VariableMeta(
                attr=name,
                flat=flat,
                name=fname,
                vr=-1,
                kind="Real",
                causality="output",
                variability="continuous",
                initial="calculated",
                unit=unit,
                description=description,
                start=None,
                depends_on=tuple(depends_on),
                init_depends_on=tuple(depends_on if init_depends_on is None else init_depends_on),
                getter=getter,
            )
            self._register(meta, None)

    def fmi3_variables(self) -> list[Fmi3Variable]:
        """The declared variables as FMI 3.0 variables: each vector or matrix is one array.

        Entries of one array attribute (``K[1,1]``, ``K[1,2]``, ...) are grouped into
        the variable ``K`` with the attribute's shape; scalars stay as they are.

        Returns
        -------
        list of Fmi3Variable
            In value-reference order.
        """
        out: list[Fmi3Variable] = []
        for m in self.meta:
            if m.flat > 0 and out and out[-1].entries[0].attr == m.attr and out[-1].shape:
                out[-1].entries.append(m)
                continue
            shape = tuple(np.shape(getattr(self, m.attr))) if m.flat >= 0 and m.attr else ()
            out.append(Fmi3Variable(m.attr if shape else m.name, m.vr, shape, [m]))
        for v in out:
            if v.shape and v.size != int(np.prod(v.shape)):
                raise ValueError(f"array {v.name}: {v.size} entries declared for shape {v.shape}")
        return out

    def fmi3_layout(self) -> list[tuple[int, str]]:
        """Per scalar value reference: (size of the FMI 3.0 variable starting there, FMI 3.0 type).

        The FMU runtime's FMI 3.0 layer expands an array's value reference to its entries
        with it; the size is 0 for the entries after an array's first.

        Returns
        -------
        list of (int, str)
            Length ``len(self.meta)``.
        """
        layout = [(0, FMI3_TYPES[m.kind]) for m in self.meta]
        for v in self.fmi3_variables():
            layout[v.vr] = (v.size, v.type)
        return layout

    def input_names(self, name: str) -> list[str]:
        """FMI names of the declared input (or any variable) ``name`` (``x`` -> ``x[1]``, ...)."""
        return [m.name for m in self.meta if m.name == name or m.name.startswith(name + "[")]

    # ------------------------------------------------------------------ to implement
    def declare(self) -> None:
        """Declare parameters, inputs and outputs (called from ``__init__``)."""
        raise NotImplementedError

    def setup(self) -> None:
        """Build the internal state from the validated parameters (end of initialization)."""
        raise NotImplementedError

    def step(self, t: float, h: float) -> None:
        """Advance from ``t`` to ``t + h`` with the inputs held; update the outputs."""
        raise NotImplementedError

    def compute_outputs(self) -> None:
        """Compute the outputs from the current state and inputs (initialization mode)."""
        raise NotImplementedError

    def validate(self) -> list[str]:
        """Cross-parameter checks beyond the per-entry ones; return reasons (empty if fine)."""
        return []

    def internal_state(self) -> dict[str, Any]:
        """Everything beyond the registered variables that the next step depends on."""
        return {}

    def set_internal_state(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`internal_state` returned."""

    # ------------------------------------------------------------------ FMI callbacks
    def _error(self, msg: str) -> None:
        self.log(f"{self.fmu_name} '{self.instance_name}': {msg}", Fmi2Status.error)

    def _refuse(self, msg: str) -> None:
        """Log an out-of-order or invalid call and fail it."""
        self._error(msg)
        raise FmuCallError(msg)

    def setup_experiment(
        self, start_time: float, stop_time: float | None = None, tolerance: float | None = None
    ) -> None:
        self.start_time = float(start_time)

    def enter_initialization_mode(self) -> None:
        if self._initializing or self._initialized or self._terminated:
            first = "fmi3InstantiateCoSimulation" if self.fmi_api == "fmi3" else "fmi2Instantiate/fmi2SetupExperiment"
            self._refuse(f"{self.fmi_api}EnterInitializationMode called out of order (only once, after {first})")
        self._initializing = True
        self._dirty = True

    def _check_parameters(self) -> list[str]:
        problems = []
        for m in self.meta:
            if m.causality != "parameter":
                continue
            v = m.getter()
            if not math.isfinite(v):
                problems.append(f"parameter {m.name} = {v!r} is not finite")
                continue
            if abs(v) > PARAMETER_BOUND:
                problems.append(f"parameter {m.name} = {v:g} is out of range (|value| <= {PARAMETER_BOUND:g})")
                continue
            if m.check is not None:
                reason = m.check(v)
                if reason:
                    problems.append(f"parameter {m.name} = {v:g} {reason}")
        if not problems:
            problems.extend(self.validate())
        return problems

    def exit_initialization_mode(self) -> None:
        if not self._initializing:
            self._refuse(f"{self.fmi_api}ExitInitializationMode called without {self.fmi_api}EnterInitializationMode")
        problems = self._check_parameters()
        if problems:
            for p in problems:
                self._error(p)
            raise FmuParameterError("; ".join(problems))
        bad = self._bad_inputs()
        if bad:
            self._error(bad)
            raise FmuParameterError(bad)
        try:
            self.setup()
            self.compute_outputs()
        except FmuStepError as exc:
            self._error(f"initialization failed: {exc}")
            raise
        self._initializing = False
        self._initialized = True
        self._dirty = False

    #: a C-contiguous 2-D float array holding every array input (set by slaves that stack
    #: them), with :attr:`_input_scalars` the names of the float inputs outside it: while all
    #: are finite and within the smallest bound, one kernel call and a comparison per scalar
    #: check them
    _input_block: np.ndarray | None = None
    _input_scalars: tuple[str, ...] = ()

    def _bad_inputs(self) -> str | None:
        block = self._input_block
        if block is not None:
            d = self.__dict__
            bound = d.get("_input_bound")
            if bound is None:
                bound = self._input_bound = min((m.bound for m in self._inputs), default=math.inf)
            ok = max_abs(block) <= bound
            for name in self._input_scalars:
                if not abs(d[name]) <= bound:
                    ok = False
                    break
            if ok:
                return None
        for m in self._inputs:
            v = m.getter()
            if not math.isfinite(v):
                return f"input {m.name} = {v!r} is not finite"
            if abs(v) > m.bound:
                return f"input {m.name} = {v:g} exceeds its bound {m.bound:g}"
        return None

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self._terminated:
            self._error(f"{self.fmi_api}DoStep called after {self.fmi_api}Terminate")
            return False
        if not self._initialized:
            self._error(f"{self.fmi_api}DoStep called before initialization ended")
            return False
        if not (step_size > 0.0 and math.isfinite(step_size) and math.isfinite(current_time)):
            self._error(f"invalid step: t = {current_time!r}, h = {step_size!r} (need h > 0)")
            return False
        if not self._inputs_ok:
            bad = self._bad_inputs()
            if bad:
                self._error(f"at t = {current_time:.9g} s: {bad}; step rejected")
                return False
            self._inputs_ok = True
        try:
            self.step(current_time, step_size)
        except FmuStepError as exc:
            self._error(f"at t = {current_time:.9g} s: {exc}")
            return False
        if self.stop_requested:  # FMI 2.0: fmi2Discard, then fmi2GetBooleanStatus(fmi2Terminated) is true
            self.log(f"{self.fmu_name} '{self.instance_name}': asks to end the simulation at "
                     f"t = {current_time + step_size:.9g} s", Fmi2Status.ok)
            return False
        return True

    def terminate(self) -> None:
        self._terminated = True

    def _check_vrs(self, vrs: list[int], function: str) -> None:
        n = len(self.meta)
        for vr in vrs:
            if not 0 <= vr < n:
                self._refuse(f"{function}: value reference {vr} does not exist (0..{n - 1})")

    def get_real(self, vrs: list[int]) -> list[float]:
        self._check_vrs(vrs, "fmi2GetReal")
        if self._initializing and self._dirty:
            try:
                self.setup()
                self.compute_outputs()
            except (FmuStepError, ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
                self._error(f"initial outputs cannot be computed yet: {exc}")
            self._dirty = False
        g = self._getters
        return [float(g[vr]()) for vr in vrs]

    def get_integer(self, vrs: list[int]) -> list[int]:
        self._check_vrs(vrs, "fmi2GetInteger")
        g = self._getters
        return [int(g[vr]()) for vr in vrs]

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        self._check_vrs(vrs, "fmi2SetReal")
        s = self._setters
        for vr, v in zip(vrs, values, strict=False):
            setter = s[vr]
            m = self.meta[vr]
            if setter is None:
                self._refuse(f"variable {m.name} ({m.causality}) cannot be set")
            if m.causality == "parameter" and m.variability == "fixed" and (self._initialized or self._terminated):
                self._refuse(f"parameter {m.name} is fixed: it can only be set before the end of initialization")
            setter(v)

    def set_integer(self, vrs: list[int], values: list[int]) -> None:
        self.set_real(vrs, values)  # type: ignore[arg-type]

    # ------------------------------------------------------------------ runtime fast path
    def fmi_fast_access(self) -> list[tuple[str, int, bool]] | None:
        """Where the FMU runtime may read and write Real variables directly while stepping.

        Returns
        -------
        list of (attribute, flat index, settable, bound) or None
            One entry per value reference: the attribute holding the value, the index into
            its C-ordered float64 array (-1 for a float attribute, -2 for a variable the
            runtime must leave to :meth:`get_real`/:meth:`set_real`, e.g. an Integer),
            whether the runtime may write it between steps (inputs only), and the largest
            magnitude the input accepts: the runtime checks every value it writes (finite
            and within the bound) and clears ``_inputs_ok`` when one is not, so that the
            next :meth:`do_step` checks the inputs and rejects the step. None when a
            subclass overrides ``get_real`` or ``set_real``: every call then goes through
            them. Between ``fmi2ExitInitializationMode`` and ``fmi2Terminate`` (see
            :meth:`fmi_fast_ready`) a direct read equals ``get_real`` and a direct write
            equals ``set_real`` on these entries, which is what makes the shortcut exact.
        """
        cls = type(self)
        if cls.get_real is not FuzzySlave.get_real or cls.set_real is not FuzzySlave.set_real:
            return None
        return [(m.attr, m.flat, m.causality == "input", float(m.bound))
                if m.kind == "Real" and m.attr else ("", -2, False, math.inf) for m in self.meta]

    def fmi_fast_ready(self) -> bool:
        """True while stepping (initialized, not terminated): the runtime's fast path applies."""
        return self._initialized and not self._initializing and not self._terminated

    # ------------------------------------------------------------------ FMU state
    def _get_fmu_state(self) -> dict[str, Any]:
        return {
            "vars": {m.name: m.getter() for m in self.meta},
            # before initialization ends, setup() has not built the internal state yet:
            # the state is the variables and flags (exiting initialization builds it again)
            "internal": _copy(self.internal_state()) if self._initialized else None,
            "flags": [self._initializing, self._initialized],
        }

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        by_name = {m.name: (m, self._setters[m.vr]) for m in self.meta}
        for name, value in state["vars"].items():
            m, setter = by_name[name]
            if setter is not None:
                setter(value)
            else:  # outputs: restore the stored attribute directly
                self._restore_output(m, value)
        if state["internal"] is not None:
            self.set_internal_state(_copy(state["internal"]))
        self._initializing, self._initialized = state["flags"]
        self._dirty = False

    def _restore_output(self, m: VariableMeta, value: float) -> None:
        if m.flat >= 0:
            getattr(self, m.attr).flat[m.flat] = value
        else:
            setattr(self, m.attr, value)

    @staticmethod
    def _fmu_state_to_bytes(state: dict[str, Any]) -> bytes:
        return json.dumps(_encode(state)).encode("utf-8")

    @staticmethod
    def _fmu_state_from_bytes(state: bytes) -> dict[str, Any]:
        return _decode(json.loads(state.decode("utf-8")))
