"""One FMU instance driven through FMI 2.0 co-simulation calls (fmpy's ctypes layer).

Values are exchanged through preallocated ctypes arrays addressed by value
reference; the model description is read with fmpy's reader. Each instance has its
own logger callback, and an FMU's library is unloaded when its last instance is
freed; the workarounds that FMUs built on pythonfmu's wrapper need instead are chosen
per FMU in :mod:`orchestrator.quirks`.
"""

from __future__ import annotations

import ctypes
import hashlib
import itertools
import logging
import math
import weakref
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.model_description import ModelDescription, ScalarVariable

from . import scratch
from .archive import env_int, safe_extract
from .errors import FMUError, SystemStructureError
from .quirks import RuntimeQuirks, quirks_for
from .safeio import check_regular
from .structure import safe_name

__all__ = ["FMI3_KIND", "DiscretePort", "Element", "FmuInstance", "FmuImage", "RealPort", "StringTable",
           "add_log_tap", "fmi3_elements", "keep_log_line", "load_image", "release_images"]

logger = logging.getLogger(__name__)

_STATUS = ["OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING"]
_libc = ctypes.CDLL(None)
_calloc = _libc.calloc
_calloc.restype = ctypes.c_void_p
_calloc.argtypes = [ctypes.c_size_t, ctypes.c_size_t]
_free = _libc.free
_free.argtypes = [ctypes.c_void_p]
_free.restype = None


@dataclass
class Element:
    """One scalar of an FMI 3.0 variable, as the orchestrator sees a variable: the variable
    itself, or one element of an array named as FMI 2.0 names array elements (``K[1,2]``,
    row-major, 1-based), with its type as the FMI 2.0 type of the same meaning.

    Attributes
    ----------
    type : str
        ``Real`` (Float64, Float32), ``Integer`` (Int8 ... UInt64), ``Boolean``, ``String``,
        ``Enumeration``; Binary and Clock keep their names (not exchanged).
    fmi3_type : str
        The FMI 3.0 type (``Float64``, ``Int32``, ...).
    offset, size : int
        Position of the element in its variable's values and their number (1 for a scalar).
    """

    name: str
    type: str
    fmi3_type: str
    valueReference: int
    offset: int
    size: int
    causality: str
    variability: str | None
    initial: str | None
    start: str | None
    unit: str | None
    description: str | None
    declaredType: Any
    variable: Any


#: the FMI 2.0 type of the same meaning as each FMI 3.0 type
FMI3_KIND = {"Float64": "Real", "Float32": "Real", "Boolean": "Boolean", "String": "String",
             "Enumeration": "Enumeration", "Binary": "Binary", "Clock": "Clock",
             **{f"{u}Int{n}": "Integer" for u in ("", "U") for n in (8, 16, 32, 64)}}


#: most scalars (array elements counted one by one) of an FMI 3.0 model the orchestrator
#: handles, each one a Python object (about 1 KB); ``FUZZYCOSIM_MAX_ARRAY_ELEMENTS``
#: overrides it (a 7 KB model description declaring a 1e9-element output would otherwise
#: exhaust the memory before the first call)
MAX_ARRAY_ELEMENTS = 200_000
#: log lines kept per instance (the last ones; an FMU logging at every step would
#: otherwise grow its instance's log without bound) and the longest line kept, characters
MAX_LOG_LINES = 1000
MAX_LOG_LINE = 8192


def fmi3_elements(md: ModelDescription) -> dict[str, Element]:
    """Every scalar of an FMI 3.0 model description (arrays element by element), by name.

    Raises
    ------
    SystemStructureError
        An array whose start values do not match its shape.
    """
    out: dict[str, Element] = {}
    limit = env_int("FUZZYCOSIM_MAX_ARRAY_ELEMENTS", MAX_ARRAY_ELEMENTS)
    total = 0
    for v in md.modelVariables:
        if v.causality == "independent":
            continue
        shape = tuple(int(n) for n in v.shape or ())
        size = math.prod(shape) if shape else 1  # Python integers: no overflow for absurd shapes
        total += size
        if total > limit:  # checked before anything is allocated per element
            raise SystemStructureError(
                f"FMU {md.modelName}: {v.name} of shape {list(shape)} brings the array elements to "
                f"{total:,}, more than the limit of {limit:,} (FUZZYCOSIM_MAX_ARRAY_ELEMENTS to allow more)")
        starts: list[str | None] = [v.start] if not shape else (v.start.split() if v.start is not None else
                                                                [None] * size)
        if shape and len(starts) == 1 and size > 1:
            starts = starts * size  # one start value for every element
        if len(starts) != size:
            raise SystemStructureError(f"FMU {md.modelName}: {v.name} has {len(starts)} start values for "
                                       f"shape {list(shape)}")
        for k, index in enumerate(np.ndindex(*shape) if shape else [()]):
            name = v.name + ("[" + ",".join(str(i + 1) for i in index) + "]" if shape else "")
            out[name] = Element(name, FMI3_KIND.get(v.type, v.type), v.type, v.valueReference, k, size,
                                v.causality, v.variability, v.initial, starts[k], v.unit, v.description,
                                v.declaredType, v)
    return out


@dataclass
class FmuImage:
    """An extracted FMU: its path, model description and unzip folder (shared by instances).

    ``variables`` holds the model's scalars by name: FMI 2.0 scalar variables, or the
    :class:`Element` s of an FMI 3.0 model (arrays element by element).
    """

    path: Path
    md: ModelDescription
    unzip_dir: Path
    variables: dict[str, Any]
    quirks: RuntimeQuirks

    @property
    def fmi3(self) -> bool:
        """True for an FMI 3.0 FMU."""
        return str(self.md.fmiVersion).startswith("3.")

    def feedthrough(self) -> dict[str, set[str]]:
        """For each output (scalar or array element), the inputs it depends on directly
        (``ModelStructure``; no ``dependencies`` attribute: every input)."""
        md = self.md
        inputs = [n for n, v in self.variables.items() if v.causality == "input"]
        deps: dict[str, set[str]] = {}
        if not self.fmi3:
            for unknown in md.outputs:
                v = unknown.variable
                if unknown.dependencies is None:
                    deps[v.name] = set(inputs)
                else:
                    deps[v.name] = {d.name for d in unknown.dependencies if d.causality == "input"}
            return deps
        by_variable: dict[str, list[str]] = {}
        for n, e in self.variables.items():
            by_variable.setdefault(e.variable.name, []).append(n)
        for unknown in md.outputs:
            if unknown.dependencies is None:
                on = set(inputs)
            else:
                on = {n for d in unknown.dependencies if d.causality == "input" for n in by_variable.get(d.name, [])}
            for n in by_variable.get(unknown.variable.name, []):
                deps[n] = on
        return deps

    def variable(self, name: str, where: str) -> ScalarVariable:
        try:
            return self.variables[name]
        except KeyError:
            import difflib

            close = [n for n in self.variables if n.split("[")[0] == name.split("[")[0]]
            close = close or difflib.get_close_matches(name, list(self.variables), n=3)
            hint = f" (did you mean {', '.join(close[:4])}?)" if close else ""
            raise SystemStructureError(
                f"{where}: FMU {self.md.modelName} has no variable {name!r}{hint}"
            ) from None

    def cleanup(self) -> None:
        """Kept for symmetry; extracted images live until the process exits (see load_image)."""


_IMAGES: dict[tuple[str, str], FmuImage] = {}
_LIVE: weakref.WeakValueDictionary[str, FmuInstance] = weakref.WeakValueDictionary()


def load_image(path: Path) -> FmuImage:
    """Read and extract an FMU, once per process and FMU content.

    The extracted folder is shared by the FMU's instances and removed when the process
    exits; the library is loaded per instance (fmpy) and unloaded with it, unless the
    FMU's runtime must stay loaded (:mod:`orchestrator.quirks`).

    Raises
    ------
    SystemStructureError
        If the file is missing or not a co-simulation FMU 2.0.
    """
    check_regular(path, f"FMU {path}", SystemStructureError)
    with open(path, "rb") as fh:  # a regular file: no FIFO to block on
        key = (str(path.resolve()), hashlib.file_digest(fh, "sha256").hexdigest())
    if key in _IMAGES and _IMAGES[key].unzip_dir.is_dir():
        return _IMAGES[key]
    try:
        md = read_model_description(str(path))
    except Exception as exc:  # noqa: BLE001 - fmpy raises plain exceptions for bad archives
        raise SystemStructureError(f"{path}: cannot read the model description ({exc})") from None
    if md.fmiVersion not in ("2.0", "3.0") or md.coSimulation is None:
        raise SystemStructureError(f"{path}: not an FMI 2.0 or 3.0 co-simulation FMU")
    work = scratch.make_dir(f"fcs_{safe_name(md.modelName)}_")
    try:
        unzip = safe_extract(path, work)
    except BaseException:
        scratch.remove_dir(work)
        raise
    variables = fmi3_elements(md) if md.fmiVersion == "3.0" else {v.name: v for v in md.modelVariables}
    img = FmuImage(path, md, unzip, variables, quirks_for(md))
    _IMAGES[key] = img
    return img


def release_images(folder: Path) -> None:
    """Forget the loaded images of the FMUs inside ``folder`` and remove their extracted files.

    For an owner of ``folder`` (an extracted ``.ssp``) whose instances of those FMUs are
    all freed: a process that extracts many archives in turn (an exported loop FMU
    instantiated again and again) does not keep every extraction until it exits.
    """
    root = Path(folder).resolve()
    for key, img in list(_IMAGES.items()):
        if root in Path(key[0]).parents:
            del _IMAGES[key]
            made = [d for d in scratch.live_dirs() if d.resolve() == img.unzip_dir]
            for d in made or [img.unzip_dir]:
                scratch.remove_dir(d)


def _format(status: int, message: bytes | None) -> tuple[str, str]:
    text = message.decode("utf-8", "replace") if message else ""
    label = _STATUS[status] if 0 <= status < len(_STATUS) else str(status)
    return label, text


#: instances by the id they pass as ``componentEnvironment`` (see :func:`_on_log`)
_BY_ENV: weakref.WeakValueDictionary[int, FmuInstance] = weakref.WeakValueDictionary()


_LOG_TAPS: list[Callable[[str, str], None]] = []


def add_log_tap(tap: Callable[[str, str], None]) -> None:
    """Also give every FMU log line kept to ``tap(instance, line)`` (a crash record keeps the
    last ones, :mod:`fuzzycosim.supervisor`)."""
    if tap not in _LOG_TAPS:
        _LOG_TAPS.append(tap)


def keep_log_line(log: list[str], name: str, label: str, text: str) -> str:
    """Append ``[label] text`` to an instance's ``log``, cut to :data:`MAX_LOG_LINE`
    characters, keeping the last :data:`MAX_LOG_LINES` lines; return the text kept."""
    if len(text) > MAX_LOG_LINE:
        text = f"{text[:MAX_LOG_LINE]}... ({len(text)} characters)"
    log.append(f"[{label}] {text}")
    if len(log) > 2 * MAX_LOG_LINES:  # keep the last lines (amortized: trimmed every MAX_LOG_LINES)
        dropped = len(log) - MAX_LOG_LINES + 1
        del log[:dropped]
        log[0] = f"[...] {dropped} earlier log lines dropped (the last {MAX_LOG_LINES - 1} kept)"
    for tap in _LOG_TAPS:
        tap(name, log[-1])
    return text


def _on_log(environment, instance_name, status, category, message) -> None:  # noqa: ANN001
    """The FMI logger function of every instance.

    Each instance has its own callback structure whose ``componentEnvironment`` is its
    id, and messages go to the instance that id names (fmpy's message-formatting proxy,
    used for FMUs that send printf formats, holds one Python target for the whole
    process, so the target cannot be per instance). Runtimes whose library keeps one
    callback structure for all instances (pythonfmu's wrapper) are routed by instance
    name instead.
    """
    label, text = _format(status, message)
    name = instance_name.decode("utf-8", "replace") if instance_name else "?"
    target = _BY_ENV.get(environment or 0) or _LIVE.get(name)
    if target is not None:
        if not target.quirks.printf_messages:
            text = text.replace("%%", "%")  # a complete message with '%' doubled (the project's runtime)
        text = keep_log_line(target.log, name, label, text)
    # the messages travel in FMUError to the user; the log shows them with -v
    logger.log(logging.INFO if status >= 1 else logging.DEBUG, "%s: [%s] %s", name, label, text)


_LOGGER = fmi2CallbackLoggerTYPE(_on_log)  # immortal: fmpy's proxy and pythonfmu keep pointers to it


def _callback_structure(environment: int, printf_messages: bool = True) -> fmi2CallbackFunctions:
    cb = fmi2CallbackFunctions()
    cb.logger = _LOGGER
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(_calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(_free)
    cb.componentEnvironment = environment
    if not printf_messages:
        return cb
    proxy = _logger_proxy()
    if proxy is not None:
        cb.logger = proxy  # formats the message's printf arguments (a %n format: passed unformatted)
    return cb


_PROXY: list[Any] = []


def _logger_proxy() -> Any:
    """The variadic logger of ``_stepper.c`` (``fcs_logger_proxy``), which formats an FMU's
    printf message and calls :func:`_on_log`, or None without the compiled extension (the
    messages then arrive unformatted: fmpy's proxy would format a ``%n`` a careless FMU
    sends as its text and write through a garbage pointer)."""
    if not _PROXY:
        proxy = None
        try:
            from . import _stepper

            lib = ctypes.CDLL(_stepper.__file__)
            lib.fcs_set_log_target.argtypes = [ctypes.c_void_p]
            lib.fcs_set_log_target(ctypes.cast(_LOGGER, ctypes.c_void_p))
            proxy = fmi2CallbackLoggerTYPE(ctypes.cast(lib.fcs_logger_proxy, ctypes.c_void_p).value)
            _PROXY.append(lib)  # keeps the library loaded
        except (ImportError, OSError, AttributeError):  # pragma: no cover - extension not built
            logger.debug("compiled logger proxy unavailable; FMU messages are not formatted")
        _PROXY.insert(0, proxy)
    return _PROXY[0]


_SHARED_CALLBACKS: list[fmi2CallbackFunctions] = []


def _shared_callbacks() -> fmi2CallbackFunctions:
    """The one immortal callback structure for runtimes with a process-wide logger."""
    if not _SHARED_CALLBACKS:
        _SHARED_CALLBACKS.append(_callback_structure(0))
    return _SHARED_CALLBACKS[0]


_NEXT_ENV = itertools.count(1)


class FmuInstance:
    """An instantiated FMU with status checking, log capture and fast real I/O.

    Parameters
    ----------
    name : str
        Instance name (component name in the system).
    image : FmuImage
        The extracted FMU.
    """

    #: fmpy's slave class of this FMI version
    _SLAVE: Any = FMU2Slave
    #: the FMI function and fmpy's method of the calls both FMI versions make alike
    _CALLS = {"reset": ("fmi2Reset", "reset"), "terminate": ("fmi2Terminate", "terminate"),
              "get_state": ("fmi2GetFMUstate", "getFMUstate"), "set_state": ("fmi2SetFMUstate", "setFMUstate"),
              "free_state": ("fmi2FreeFMUstate", "freeFMUstate")}

    def __init__(self, name: str, image: FmuImage) -> None:
        self.name = name
        self.image = image
        self.log: list[str] = []
        self.time: float | None = None
        md = image.md
        try:
            self._fmu = self._SLAVE(
                guid=md.guid,
                unzipDirectory=str(image.unzip_dir),
                modelIdentifier=md.coSimulation.modelIdentifier,
                instanceName=name,
            )
        except Exception as exc:  # noqa: BLE001 - fmpy raises plain Exception for a missing or bad binary
            text = str(exc).replace(str(image.unzip_dir), "").strip()
            raise SystemStructureError(
                f"component {name}: cannot load the binary of {image.path.name} for this platform ({text})"
            ) from None
        self.quirks = image.quirks
        self.fatal = False
        self.errored = False  # a call returned fmi2Error: only free and reset are allowed after it
        self._library_loaded = True  # fmpy loads the library in the slave's constructor
        self._instantiated = False
        self._stepping = False  # initialization ended: stepping and terminating allowed
        self._terminated = False
        self._env = next(_NEXT_ENV)  # the id the instance's log messages carry
        self._setup_calls()

    def _setup_calls(self) -> None:
        """The logger callbacks and the step function of this FMI version."""
        if self.quirks.shared_logger:
            self._callbacks = _shared_callbacks()
        else:
            _BY_ENV[self._env] = self
            self._callbacks = _callback_structure(self._env, self.quirks.printf_messages)
        self._do_step_fn = self._raw("fmi2DoStep")

    def _named_call(self, call: str, *args: Any) -> Any:
        """One of :attr:`_CALLS`, through fmpy's method, with its status checked."""
        function, method = self._CALLS[call]
        return self._call(function, getattr(self._fmu, method), *args)

    def _call(self, function: str, fn, *args):  # noqa: ANN001, ANN202
        self.check_usable(function)
        try:
            return fn(*args)
        except FMICallException as exc:
            self.status_error(function, exc.status)  # fatal: no further call but freeing is allowed
        except OSError as exc:  # an access violation inside the FMU
            self.access_violation(function, exc)

    # ------------------------------------------------------------------ lifecycle
    def instantiate(self, logging_on: bool = True) -> None:
        f = self._fmu
        f.callbacks = self._callbacks
        f.component = f.fmi2Instantiate(
            self.name.encode("utf-8"),
            1,  # fmi2CoSimulation
            self.image.md.guid.encode("utf-8"),
            (self.image.unzip_dir / "resources").as_uri().encode("utf-8"),
            ctypes.byref(self._callbacks),
            0,
            1 if logging_on else 0,
        )
        if not f.component:
            raise FMUError(self.name, "fmi2Instantiate", 4, None, self.log)
        self._instantiated = True
        if self.quirks.shared_logger:
            _LIVE[self.name] = self

    def setup_experiment(self, start: float, stop: float | None) -> None:
        self.time = start
        self._call("fmi2SetupExperiment", self._fmu.setupExperiment, None, start, stop)

    def enter_initialization_mode(self) -> None:
        self._call("fmi2EnterInitializationMode", self._fmu.enterInitializationMode)

    def exit_initialization_mode(self) -> None:
        self._call("fmi2ExitInitializationMode", self._fmu.exitInitializationMode)
        self._stepping = True

    def _raw(self, function: str) -> Any:
        """The ctypes function itself (argument types set by fmpy), for the per-step calls:
        fmpy's Python wrapper around each call costs more than a trivial FMU's step."""
        return self._fmu._functions[function]

    def _raw_call(self, function: str, fn: Any, *args: Any) -> None:
        """Call a per-step FMI function directly; statuses as :meth:`_call` (fmpy's rule:
        anything above fmi2Warning raises)."""
        self.check_usable(function)
        try:
            status = fn(*args)
        except OSError as exc:  # an access violation inside the FMU
            self.access_violation(function, exc)
        if status > 1:
            self.status_error(function, status)

    def status_error(self, function: str, status: int) -> None:
        """Raise the FMUError of a call that returned ``status`` (> fmi2Warning)."""
        if status >= 4:
            self.fatal = True
        elif status == 3:
            self.errored = True
        raise FMUError(self.name, function, status, self.time, self.log)

    def check_usable(self, function: str) -> None:
        """Raise if an earlier call returned fmi2Fatal (FMI 2.0: no further call)."""
        if self.fatal:
            raise FMUError(self.name, function, 4, self.time,
                           [*self.log, "[FATAL] the instance is unusable after an earlier fatal status"])

    def access_violation(self, function: str, exc: OSError) -> None:
        """Raise the FMUError of a call that crashed inside the FMU (marks it fatal)."""
        self.fatal = True
        raise FMUError(self.name, function, 4, self.time, [*self.log, str(exc)]) from None

    @property
    def handle(self) -> Any:
        """The FMI component pointer (``fmi2Component``)."""
        return self._fmu.component

    @property
    def do_step_fn(self) -> Any:
        """The ctypes ``fmi2DoStep``."""
        return self._do_step_fn

    def do_step(self, t: float, h: float) -> None:
        self.time = t
        self._raw_call("fmi2DoStep", self._do_step_fn, self._fmu.component, t, h, 1)

    def reset(self) -> None:
        """``fmi2Reset``: back to the state after instantiation."""
        self._named_call("reset")
        self.errored = False
        self._terminated = False
        self._stepping = False

    def terminate(self) -> None:
        """``fmi2Terminate``, if the FMI state machine allows it: only after initialization
        ended and no call returned ``fmi2Error`` or ``fmi2Fatal`` (such an instance is freed,
        not terminated)."""
        if self._instantiated and self._stepping and not self._terminated and not (self.fatal or self.errored):
            self._terminated = True
            self._named_call("terminate")

    def free(self) -> None:
        """``fmi2FreeInstance``, then unload the library (fmpy loaded it for this instance).

        What a runtime with quirks needs instead (an instance kept after ``fmi2Fatal``, a
        library kept loaded) is decided by :mod:`orchestrator.quirks`.
        """
        if self._instantiated:
            self._instantiated = False
            if self.fatal and self.quirks.leak_after_fatal:
                logger.debug("%s: not freed after a fatal status (%s)", self.name, self.quirks.name)
                self._library_loaded = False  # the leaked instance still uses the library
                return
            self._fmu.fmi2FreeInstance(self._fmu.component)
        if self._library_loaded and not self.quirks.keep_loaded:
            self._library_loaded = False
            self._fmu.freeLibrary()

    # ------------------------------------------------------------------ values
    def make_discrete_port(self, names: list[str], kind: str, where: str,
                           strings: StringTable | None = None) -> DiscretePort:
        """Preallocated buffers for Integer/Enumeration (``kind="Integer"``), Boolean or
        String ``names`` (String values are indices into ``strings``)."""
        vrs = [self.image.variable(n, where).valueReference for n in names]
        return DiscretePort(self, names, vrs, kind, strings)

    def make_real_port(self, names: list[str], where: str) -> RealPort:
        """Preallocated value-reference and value arrays for ``names``."""
        vrs = [self.image.variable(n, where).valueReference for n in names]
        return RealPort(self, names, vrs)

    def set_start(self, name: str, value: float | bool | str, where: str) -> None:
        """Set a parameter or input start value of any FMI 2.0 type.

        Real takes numbers; Integer whole numbers in the 32-bit range; Boolean ``true``/
        ``false`` or 1/0; String text; Enumeration an item's value or name.

        Raises
        ------
        SystemStructureError
            For an output or local variable, or a value that does not fit the type.
        """
        v = self.image.variable(name, where)
        ref = f"{self.name}.{name}"
        if v.causality not in ("parameter", "input"):
            raise SystemStructureError(
                f"{where}: {ref} has causality {v.causality}; only parameters and inputs take start values"
            )
        self._write_start(name, v, self._start_value(v, value, where, ref))

    #: the range of an FMI 2.0 Integer (a 32-bit int: a larger value would wrap)
    INTEGER_RANGE = (-(2**31), 2**31 - 1)

    def _integer_range(self, v: Any) -> tuple[int, int]:
        return self.INTEGER_RANGE

    def _start_value(self, v: Any, value: float | bool | str, where: str, ref: str) -> float | bool | str:
        """``value`` checked against and converted to the type of ``v`` (number, flag or text)."""
        if v.type == "Real":
            if isinstance(value, str):
                raise SystemStructureError(f"{where}: {ref} is Real; {value!r} is not a number")
            try:
                return float(value)
            except OverflowError:  # an integer beyond the floats (a system file's exact integer)
                raise SystemStructureError(f"{where}: {ref} = {value} is beyond the range of a Real") from None
        if v.type in ("Integer", "Enumeration"):
            number = self._enumeration_value(v, value, where) if v.type == "Enumeration" else value
            if isinstance(number, str) or (not isinstance(number, int) and not float(number).is_integer()):
                raise SystemStructureError(f"{where}: {ref} must be an integer, got {value!r}")
            lo, hi = self._integer_range(v)
            if not lo <= int(number) <= hi:
                kind = getattr(v, "fmi3_type", "Integer")
                raise SystemStructureError(f"{where}: {ref} = {int(number)} is outside the FMI {kind} range "
                                           f"[{lo}, {hi}]")
            return int(number)
        if v.type == "Boolean":
            truth = {"true": True, "false": False, "1": True, "0": False}
            if isinstance(value, str) and value.lower() in truth:
                return truth[value.lower()]
            if isinstance(value, (bool, int, float)) and not isinstance(value, str) and value in (0, 1):
                return bool(value)
            raise SystemStructureError(f"{where}: {ref} is Boolean; {value!r} is not true/false")
        if v.type == "String":
            return value if isinstance(value, str) else (f"{value:g}" if isinstance(value, float) else str(value))
        raise SystemStructureError(f"{where}: {ref} of type {v.type} unsupported")

    def _write_start(self, name: str, v: Any, value: float | bool | str) -> None:
        """Set one checked start value (``fmi2Set{Real,Integer,Boolean,String}``)."""
        vr = [v.valueReference]
        if v.type == "Real":
            self._call("fmi2SetReal", self._fmu.setReal, vr, [value])
        elif v.type in ("Integer", "Enumeration"):
            self._call("fmi2SetInteger", self._fmu.setInteger, vr, [value])
        elif v.type == "Boolean":
            self._call("fmi2SetBoolean", self._fmu.setBoolean, vr, [value])
        else:
            self._call("fmi2SetString", self._fmu.setString, vr, [value])

    @staticmethod
    def _enumeration_value(v: ScalarVariable, value: float | bool | str, where: str) -> float | str:
        """An Enumeration's value from its item name (or the number itself, an int kept
        exact), checked against the items."""
        items = getattr(getattr(v, "declaredType", None), "items", None) or []
        by_name = {it.name: int(it.value) for it in items}
        if isinstance(value, str):
            if value not in by_name:
                raise SystemStructureError(f"{where}: {v.name} has no item {value!r} (items: {sorted(by_name)})")
            return by_name[value]
        if by_name and int(value) not in by_name.values():
            raise SystemStructureError(f"{where}: {v.name} = {value!r} is not one of its items {by_name}")
        return value if isinstance(value, int) else float(value)

    def asks_to_terminate(self) -> bool:
        """``fmi2GetBooleanStatus(fmi2Terminated)``: whether the FMU wants the simulation to
        end (asked after a discarded step); False if it cannot say."""
        fn = self._fmu._functions.get("fmi2GetBooleanStatus")
        if fn is None or self.fatal:
            return False
        flag = ctypes.c_int(0)
        try:
            status = fn(self._fmu.component, 3, ctypes.byref(flag))  # 3 = fmi2Terminated
        except OSError:
            return False
        return status == 0 and bool(flag.value)

    def check_capability(self, flag: str, what: str) -> None:
        """Raise a one-line error unless the model description declares ``flag`` true
        (``canGetAndSetFMUstate``, ``canSerializeFMUstate``, ...)."""
        if not getattr(self.image.md.coSimulation, flag, False):
            raise SystemStructureError(f"component {self.name}: {self.image.md.modelName} cannot {what} "
                                       f"({flag} is not true in its model description)")

    def get_state(self) -> ctypes.c_void_p:
        self.check_capability("canGetAndSetFMUstate", "save its state")
        return self._named_call("get_state")

    def set_state(self, state: ctypes.c_void_p) -> None:
        self.check_capability("canGetAndSetFMUstate", "restore a state")
        self._named_call("set_state", state)

    def free_state(self, state: ctypes.c_void_p) -> None:
        self._named_call("free_state", state)


class RealPort:
    """A fixed set of Real variables of one instance, read or written in one FMI call."""

    def __init__(self, inst: FmuInstance, names: list[str], vrs: list[int]) -> None:
        self.inst = inst
        self.names = names
        self.n = len(vrs)
        # public: the master's written-out stepping loop calls set_fn/get_fn(handle, vr, n, buf)
        self.vr = (ctypes.c_uint * self.n)(*vrs)
        self.buf = (ctypes.c_double * self.n)()
        self.values = np.frombuffer(self.buf, dtype=np.float64) if self.n else np.zeros(0)
        self.get_fn = inst._raw("fmi2GetReal")
        self.set_fn = inst._raw("fmi2SetReal")

    def read(self) -> np.ndarray:
        """Get the values (``fmi2GetReal``) into :attr:`values` (a view, no copy)."""
        if self.n:
            inst = self.inst
            inst._raw_call("fmi2GetReal", self.get_fn, inst.handle, self.vr, self.n, self.buf)
        return self.values

    def write(self, values: np.ndarray | None = None) -> None:
        """Set the values (``fmi2SetReal``) from ``values`` or from :attr:`values`."""
        if self.n:
            if values is not None:
                self.values[:] = values
            inst = self.inst
            inst._raw_call("fmi2SetReal", self.set_fn, inst.handle, self.vr, self.n, self.buf)


class StringTable:
    """The distinct String values of a run, each stored once; the master's value vector
    holds a String output as its index here (exact as a float64).

    Parameters
    ----------
    limit : int
        At most this many distinct values (an FMU writing a new text at every step would
        otherwise grow the table without bound).
    limit_bytes : int
        At most this many characters in all (3000 distinct 1 MB texts would otherwise take
        gigabytes before the count limit is reached).
    """

    def __init__(self, limit: int = 100_000, limit_bytes: int = 256 << 20) -> None:
        self.limit = limit
        self.limit_bytes = limit_bytes
        self._bytes = 0
        self._texts: list[str] = [""]
        self._index: dict[str, int] = {"": 0}

    def index(self, text: str) -> int:
        """The index of ``text`` (added if new)."""
        i = self._index.get(text)
        if i is None:
            if len(self._texts) >= self.limit:
                raise SystemStructureError(
                    f"more than {self.limit} distinct String values in one run; record fewer String outputs"
                )
            self._bytes += len(text)
            if self._bytes > self.limit_bytes:
                raise SystemStructureError(
                    f"the distinct String values of the run exceed {self.limit_bytes >> 20} MB (the last one "
                    f"{len(text):,} characters); record fewer String outputs"
                )
            i = self._index[text] = len(self._texts)
            self._texts.append(text)
        return i

    def __getitem__(self, i: float) -> str:
        return self._texts[int(i)]

    def __len__(self) -> int:
        return len(self._texts)


class DiscretePort:
    """A fixed set of Integer (and Enumeration), Boolean or String variables of one
    instance, read or written in one FMI call; :attr:`values` holds them as float64 (exact
    for 32-bit integers; a String as its index in a :class:`StringTable`), as the master's
    value vector does."""

    def __init__(self, inst: FmuInstance, names: list[str], vrs: list[int], kind: str,
                 strings: StringTable | None = None) -> None:
        if kind not in ("Integer", "Boolean", "String"):
            raise ValueError(kind)
        if kind == "String" and strings is None:
            raise ValueError("a String port needs a StringTable")
        self.inst = inst
        self.names = names
        self.kind = kind
        self.strings = strings
        self.n = len(vrs)
        self.vr = (ctypes.c_uint * self.n)(*vrs)
        # fmi2Integer and fmi2Boolean are both int; fmi2String is const char*
        self.buf = (ctypes.c_char_p * self.n)() if kind == "String" else (ctypes.c_int * self.n)()
        self.values = np.zeros(self.n)
        self.get_fn = inst._raw(f"fmi2Get{kind}")
        self.set_fn = inst._raw(f"fmi2Set{kind}")
        self._init_manipulation()

    def _init_manipulation(self) -> None:
        """Manipulation (scenario events), made on first use: the value written is
        ``override`` where ``mask`` is set, else the connected value (for an input without
        a connection, marked ``fixed``: ``fixed_value``) plus ``bias``."""
        self.mask: np.ndarray | None = None
        self.override = np.zeros(self.n)
        self.bias = np.zeros(self.n)
        self.fixed = np.zeros(self.n, dtype=bool)
        self.fixed_value = np.zeros(self.n)

    def manipulation(self) -> None:
        """Make the manipulation arrays (all inactive but the fixed inputs)."""
        if self.mask is None:
            self.mask = np.zeros(self.n, dtype=bool)

    def read(self) -> np.ndarray:
        """Get the values into :attr:`values` (Boolean as 0.0/1.0, String as its index)."""
        if self.n:
            inst = self.inst
            inst._raw_call(f"fmi2Get{self.kind}", self.get_fn, inst.handle, self.vr, self.n, self.buf)
            self._from_buffer(self.buf, self.values)
        return self.values

    def write(self, values: np.ndarray | None = None) -> None:
        """Set the values from ``values`` or :attr:`values` (rounded to integers; Boolean: != 0;
        String: the texts of the indices)."""
        if self.n:
            self._manipulated(values)
            self._to_buffer(self.values, self.buf)
            inst = self.inst
            inst._raw_call(f"fmi2Set{self.kind}", self.set_fn, inst.handle, self.vr, self.n, self.buf)

    def _manipulated(self, values: np.ndarray | None) -> None:
        """:attr:`values` from ``values`` (if given), then the scenario's manipulation."""
        if values is not None:
            self.values[:] = values
        if self.mask is not None:
            base = np.where(self.fixed, self.fixed_value, self.values)
            self.values[:] = np.where(self.mask, self.override, base + self.bias)

    def _from_buffer(self, buf: Any, out: np.ndarray) -> None:
        """FMI values (a ctypes array) into the float64 ``out`` (Boolean 0/1, String as index)."""
        if self.kind == "String":
            table = self.strings
            assert table is not None
            for i, raw in enumerate(buf):
                out[i] = table.index((raw or b"").decode("utf-8", "replace"))
            return
        out[:] = buf
        if self.kind == "Boolean":
            out[:] = out != 0.0

    def _to_buffer(self, values: np.ndarray, buf: Any) -> None:
        """Float64 ``values`` into FMI values (rounded integers, Boolean != 0, String texts)."""
        if self.kind == "String":
            table = self.strings
            assert table is not None
            for i, x in enumerate(values):
                buf[i] = table[x].encode("utf-8")
        elif self.kind == "Real":
            buf[:] = values.tolist()
        else:
            ints = np.rint(values) if self.kind == "Integer" else (values != 0.0)
            for i, x in enumerate(ints):
                buf[i] = int(x)
