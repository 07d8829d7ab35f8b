"""FMI 3.0 co-simulation FMUs in the orchestrator: the instance and port interface of
:mod:`orchestrator.fmu`, over fmpy's FMI 3.0 bindings.

An FMI 3.0 model's scalars are its :class:`~.fmu.Element` s: scalar variables as they are,
arrays element by element under the names FMI 2.0 gives array elements (``K[1,2]``), each
with the FMI 2.0 type of the same meaning (Float64 and Float32 are Real, Int8 ... UInt64
Integer). So a system connects, records, parameterizes and manipulates FMI 3.0 and FMI 2.0
components alike. A port reads or writes its variables with one ``fmi3Get{Type}`` /
``fmi3Set{Type}`` call per FMI 3.0 type, whole arrays at a time: a port holding only some
elements of an input array writes the others as they were (read once before the first
write). A step that sets ``terminateSimulation`` ends the run there, as an FMI 2.0
``fmi2Terminated`` does.
"""

from __future__ import annotations

import ctypes
import logging
import weakref
from dataclasses import dataclass
from typing import Any

import numpy as np
from fmpy.fmi3 import FMU3Slave, fmi3IntermediateUpdateCallback, fmi3LogMessageCallback

from .errors import FMUError, SystemStructureError
from .fmu import DiscretePort, Element, FmuImage, FmuInstance, StringTable, keep_log_line

__all__ = ["Fmu3Instance", "Port3", "new_instance"]

logger = logging.getLogger(__name__)

#: ctypes type and the name in ``fmi3Get<Name>`` of each FMI 3.0 type that is exchanged
_TYPES: dict[str, tuple[Any, str]] = {
    "Float64": (ctypes.c_double, "Float64"), "Float32": (ctypes.c_float, "Float32"),
    "Int8": (ctypes.c_int8, "Int8"), "UInt8": (ctypes.c_uint8, "UInt8"),
    "Int16": (ctypes.c_int16, "Int16"), "UInt16": (ctypes.c_uint16, "UInt16"),
    "Int32": (ctypes.c_int32, "Int32"), "UInt32": (ctypes.c_uint32, "UInt32"),
    "Int64": (ctypes.c_int64, "Int64"), "UInt64": (ctypes.c_uint64, "UInt64"),
    "Enumeration": (ctypes.c_int64, "Int64"), "Boolean": (ctypes.c_bool, "Boolean"),
    "String": (ctypes.c_char_p, "String"),
}
_RANGES = {f"{u}Int{n}": ((0, 2**n - 1) if u else (-(2 ** (n - 1)), 2 ** (n - 1) - 1))
           for u in ("", "U") for n in (8, 16, 32, 64)}
_RANGES["Enumeration"] = _RANGES["Int64"]


def new_instance(name: str, image: FmuImage) -> FmuInstance:
    """An instance of the FMU: :class:`Fmu3Instance` for FMI 3.0, else :class:`FmuInstance`."""
    return Fmu3Instance(name, image) if image.fmi3 else FmuInstance(name, image)


@dataclass
class _Group:
    """The elements of one FMI 3.0 type in a port: read or written in one call."""

    vr: Any  # ctypes array of the distinct value references
    nvr: int
    buf: Any  # ctypes array of every value of those variables
    total: int
    view: np.ndarray | None  # numpy view of buf (None for String)
    pos: np.ndarray  # position of each element in buf
    dst: np.ndarray  # position of each element in the port
    whole: bool  # the elements are all values of their variables, in order
    get_fn: Any
    set_fn: Any
    function: str


class Port3(DiscretePort):
    """FMI 3.0 scalars or array elements of one instance, of one kind (``Real``,
    ``Integer``, ``Boolean`` or ``String``), held as float64 in :attr:`values` like the
    FMI 2.0 ports (a String as its index in a :class:`~.fmu.StringTable`).

    :attr:`get_fn` and :attr:`set_fn` take the FMI 2.0 port call's arguments
    ``(handle, vr, n, buf)`` (ignored) and return the worst status, so the master's stepping
    loop drives both versions alike.
    """

    def __init__(self, inst: Fmu3Instance, names: list[str], elements: list[Element], kind: str,
                 strings: StringTable | None = None) -> None:
        if kind == "String" and strings is None:
            raise ValueError("a String port needs a StringTable")
        self.inst = inst
        self.names = names
        self.kind = kind
        self.strings = strings
        self.n = len(names)
        self.values = np.zeros(self.n)
        self.vr = None
        self.buf = None
        self._init_manipulation()
        self._groups: list[_Group] = []
        for t in dict.fromkeys(e.fmi3_type for e in elements):
            if t not in _TYPES:
                raise SystemStructureError(f"component {inst.name}: {t} variables are not exchanged")
            ctype, fname = _TYPES[t]
            members = [(j, e) for j, e in enumerate(elements) if e.fmi3_type == t]
            first: dict[int, int] = {}
            total = 0
            for _, e in members:
                if e.valueReference not in first:
                    first[e.valueReference] = total
                    total += e.size
            pos = np.array([first[e.valueReference] + e.offset for _, e in members], dtype=int)
            buf = (ctype * total)()
            view = None if t == "String" else np.ctypeslib.as_array(buf)
            whole = len(members) == total and bool(np.all(pos == np.arange(total)))
            self._groups.append(_Group(
                (ctypes.c_uint * len(first))(*first), len(first), buf, total, view, pos,
                np.array([j for j, _ in members], dtype=int), whole,
                inst._raw(f"fmi3Get{fname}"), inst._raw(f"fmi3Set{fname}"), fname))
        self._primed = all(g.whole for g in self._groups)
        self.get_fn = self._get
        self.set_fn = self._set

    # the stepping loop's calls: (handle, vr, n, buf) -> status, as fmi2Get/SetReal
    def _get(self, handle: Any, *_: Any) -> int:
        worst = 0
        for g in self._groups:
            status = g.get_fn(handle, g.vr, g.nvr, g.buf, g.total)
            if status > worst:
                worst = status
                if status > 1:
                    self._failed = f"fmi3Get{g.function}"
                    return status
            self._unpack(g)
        return worst

    def _set(self, handle: Any, *_: Any) -> int:
        if not self._primed:
            self._prime(handle)
        worst = 0
        for g in self._groups:
            self._pack(g)
            status = g.set_fn(handle, g.vr, g.nvr, g.buf, g.total)
            if status > worst:
                worst = status
                if status > 1:
                    self._failed = f"fmi3Set{g.function}"
                    return status
        return worst

    def _prime(self, handle: Any) -> None:
        """Read the current values of partly held arrays (their other elements are written back as they are)."""
        for g in self._groups:
            if not g.whole and g.get_fn(handle, g.vr, g.nvr, g.buf, g.total) > 1:
                logger.debug("%s: the current values of %s could not be read before a first write",
                             self.inst.name, self.names)
        self._primed = True

    def _unpack(self, g: _Group) -> None:
        out = self.values
        if self.kind == "String":
            table = self.strings
            assert table is not None
            for p, j in zip(g.pos, g.dst, strict=True):
                raw = g.buf[p]
                out[j] = table.index((raw or b"").decode("utf-8", "replace"))
        elif self.kind == "Boolean":
            out[g.dst] = g.view[g.pos] != 0
        else:
            out[g.dst] = g.view[g.pos]

    def _pack(self, g: _Group) -> None:
        vals = self.values[g.dst]
        if self.kind == "String":
            table = self.strings
            assert table is not None
            for p, x in zip(g.pos, vals, strict=True):
                g.buf[p] = table[x].encode("utf-8")
        elif self.kind == "Boolean":
            g.view[g.pos] = vals != 0.0
        elif self.kind == "Integer":
            g.view[g.pos] = np.rint(vals)
        else:
            g.view[g.pos] = vals

    def read(self) -> np.ndarray:
        """Get the values into :attr:`values`."""
        if self.n:
            self.inst.check_usable("fmi3Get")
            self._checked(self._get(self.inst.handle))
        return self.values

    def write(self, values: np.ndarray | None = None) -> None:
        """Set the values from ``values`` or :attr:`values` (with the scenario's manipulation)."""
        if self.n:
            self.inst.check_usable("fmi3Set")
            self._manipulated(values)
            self._checked(self._set(self.inst.handle))

    def _checked(self, status: int) -> None:
        if status > 1:
            self.inst.status_error(getattr(self, "_failed", "fmi3Get/Set"), status)


#: instances by the id they pass as ``instanceEnvironment``
_BY_ENV3: weakref.WeakValueDictionary[int, Fmu3Instance] = weakref.WeakValueDictionary()
_STATUS = ["OK", "WARNING", "DISCARD", "ERROR", "FATAL"]


def _on_log3(environment, status, category, message) -> None:  # noqa: ANN001
    """The FMI 3.0 log message callback of every instance (routed by its environment id)."""
    label = _STATUS[status] if 0 <= status < len(_STATUS) else str(status)
    text = message.decode("utf-8", "replace") if message else ""
    target = _BY_ENV3.get(environment or 0)
    name = target.name if target is not None else "?"
    if target is not None:
        text = keep_log_line(target.log, name, label, text)
    logger.log(logging.INFO if status >= 1 else logging.DEBUG, "%s: [%s] %s", name, label, text)


_LOGGER3 = fmi3LogMessageCallback(_on_log3)  # immortal: instances keep a pointer to it
_NO_INTERMEDIATE = fmi3IntermediateUpdateCallback()


class Fmu3Instance(FmuInstance):
    """An instantiated FMI 3.0 co-simulation FMU with the interface of :class:`FmuInstance`.

    Parameters
    ----------
    name : str
        Instance name (component name in the system).
    image : FmuImage
        The extracted FMU (``fmiVersion="3.0"``).
    """

    _SLAVE = FMU3Slave
    _CALLS = {"reset": ("fmi3Reset", "reset"), "terminate": ("fmi3Terminate", "terminate"),
              "get_state": ("fmi3GetFMUState", "getFMUState"), "set_state": ("fmi3SetFMUState", "setFMUState"),
              "free_state": ("fmi3FreeFMUState", "freeFMUState")}

    def _setup_calls(self) -> None:
        """The log routing and ``fmi3DoStep`` with its output flags."""
        _BY_ENV3[self._env] = self
        self._step_raw = self._raw("fmi3DoStep")
        self._event, self._end, self._early = ctypes.c_bool(), ctypes.c_bool(), ctypes.c_bool()
        self._last = ctypes.c_double()
        self._flags = (ctypes.byref(self._event), ctypes.byref(self._end), ctypes.byref(self._early),
                       ctypes.byref(self._last))
        self._do_step_fn = self._do_step
        self._wants_end = False
        self._experiment: tuple[float, float | None] = (0.0, None)

    # ------------------------------------------------------------------ lifecycle
    def instantiate(self, logging_on: bool = True) -> None:
        f = self._fmu
        f.component = f.fmi3InstantiateCoSimulation(
            self.name.encode("utf-8"), self.image.md.guid.encode("utf-8"),
            (str(self.image.unzip_dir / "resources") + "/").encode("utf-8"),
            False, logging_on, False, False, (ctypes.c_uint * 0)(), 0,
            ctypes.c_void_p(self._env), _LOGGER3, _NO_INTERMEDIATE,
        )
        if not f.component:
            raise FMUError(self.name, "fmi3InstantiateCoSimulation", 4, None, self.log)
        self._instantiated = True

    def setup_experiment(self, start: float, stop: float | None) -> None:
        """FMI 3.0 takes the experiment with ``fmi3EnterInitializationMode``: kept until then."""
        self.time = start
        self._experiment = (start, stop)

    def enter_initialization_mode(self) -> None:
        start, stop = self._experiment
        self._call("fmi3EnterInitializationMode", self._fmu.enterInitializationMode, None, start, stop)

    def exit_initialization_mode(self) -> None:
        self._call("fmi3ExitInitializationMode", self._fmu.exitInitializationMode)
        self._stepping = True

    def _do_step(self, handle: Any, t: float, h: float, no_prior: int) -> int:
        """``fmi3DoStep`` in the FMI 2.0 call's shape; ``terminateSimulation`` is answered as
        a step that asks to end the run (status discard, :meth:`asks_to_terminate` true)."""
        status = self._step_raw(handle, t, h, bool(no_prior), *self._flags)
        if status <= 2 and self._end.value:  # OK, warning or discard with terminateSimulation
            self._wants_end = True
            return 2
        return int(status)

    def do_step(self, t: float, h: float) -> None:
        self.time = t
        status = self._do_step(self.handle, t, h, 1)
        if status > 1 and not self._wants_end:
            self.status_error("fmi3DoStep", status)

    def asks_to_terminate(self) -> bool:
        """Whether the last ``fmi3DoStep`` set ``terminateSimulation``."""
        return self._wants_end

    def reset(self) -> None:
        super().reset()
        self._wants_end = False

    def free(self) -> None:
        if self._instantiated:
            self._instantiated = False
            self._fmu.fmi3FreeInstance(self._fmu.component)
        if self._library_loaded:
            self._library_loaded = False
            self._fmu.freeLibrary()

    # ------------------------------------------------------------------ values
    def _elements(self, names: list[str], where: str) -> list[Element]:
        return [self.image.variable(n, where) for n in names]

    def make_discrete_port(self, names: list[str], kind: str, where: str,
                           strings: StringTable | None = None) -> DiscretePort:
        return Port3(self, names, self._elements(names, where), kind, strings)

    def make_real_port(self, names: list[str], where: str) -> Any:
        return Port3(self, names, self._elements(names, where), "Real")

    def _integer_range(self, v: Any) -> tuple[int, int]:
        return _RANGES.get(v.fmi3_type, self.INTEGER_RANGE)

    def _write_start(self, name: str, v: Any, value: float | bool | str) -> None:
        """One start value through a one-element port (an array element: the other elements
        are written back as they are); an integer of any width exactly as the Python int
        (a port holds float64, exact to 2**53 only)."""
        if isinstance(value, int) and not isinstance(value, bool) and v.fmi3_type in _RANGES:
            self._write_integer(v, value)
            return
        kind = {"Enumeration": "Integer"}.get(v.type, v.type)
        table = StringTable() if kind == "String" else None
        port = Port3(self, [name], [v], kind, table)
        port.values[0] = table.index(value) if table is not None else float(value)
        port.write()

    def _write_integer(self, v: Any, value: int) -> None:
        """``fmi3Set{Int8 ... UInt64}`` of one (checked) integer element, exactly."""
        ctype, fname = _TYPES[v.fmi3_type]
        vr = (ctypes.c_uint * 1)(v.valueReference)
        buf = (ctype * v.size)()
        if v.size > 1:  # an array element: the other elements are written back as they are
            self._raw_call(f"fmi3Get{fname}", self._raw(f"fmi3Get{fname}"), self.handle, vr, 1, buf, v.size)
        buf[v.offset] = value
        self._raw_call(f"fmi3Set{fname}", self._raw(f"fmi3Set{fname}"), self.handle, vr, 1, buf, v.size)
