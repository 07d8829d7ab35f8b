"""Timed events on inputs (override, bias, reset), read from YAML or JSON files.

The file format follows libcosim's scenario files, so one file drives both masters::

    description: wheel slip every 5 s
    end: 20.0                      # optional
    events:
      - time: 5.0                  # s
        model: plant               # component (instance) name
        variable: disturbance      # an input of that component
        action: bias               # override | bias | reset
        value: 0.5

A ``defaults`` mapping (model, variable, action) fills what an event leaves out, as in
libcosim. ``override`` replaces the value the input receives, ``bias`` adds to it (on top of
the connection and its linear transformation), ``reset`` removes both. An event takes
effect from the first base step whose start time is at or after its time (events are
rounded to the base-step grid, like libcosim's scenario manager).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .errors import SystemStructureError
from .structure import evaluate_number, load_data

if TYPE_CHECKING:
    from .views import InputModifier

__all__ = ["Event", "Scenario", "load_scenario"]

_ACTIONS = ("override", "bias", "reset")
#: latest event time accepted, s (integer-nanosecond time holds about 9.2e9 s)
MAX_EVENT_TIME = 9e9


@dataclass(frozen=True)
class Event:
    """One timed manipulation of an input ``model.variable``."""

    time: float
    model: str
    variable: str
    action: str
    value: float = 0.0

    @property
    def target(self) -> str:
        return f"{self.model}.{self.variable}"


@dataclass
class Scenario:
    """A list of events, applied by the execution before each base step."""

    events: list[Event]
    description: str = ""
    end: float | None = None
    source: Path | None = None

    def to_dict(self) -> dict[str, Any]:
        return {
            "description": self.description,
            "end": self.end,
            "source": str(self.source) if self.source else None,
            "events": [e.__dict__ for e in self.events],
        }


def _parse(data: Any, where: str) -> Scenario:
    if not isinstance(data, Mapping):
        raise SystemStructureError(f"{where}: a scenario file holds a mapping with 'events'")
    raw = data.get("events")
    if not isinstance(raw, list):
        raise SystemStructureError(f"{where}: 'events' must be a list")
    defaults = data.get("defaults") or {}
    if not isinstance(defaults, Mapping):
        raise SystemStructureError(f"{where}: 'defaults' must be a mapping")
    events = []
    for i, e in enumerate(raw):
        ew = f"{where}: event {i + 1}"
        if not isinstance(e, Mapping):
            raise SystemStructureError(f"{ew}: must be a mapping")
        e = {**{k: defaults[k] for k in ("model", "variable", "action") if k in defaults}, **e}
        for key in ("time", "model", "variable", "action"):
            if key not in e:
                raise SystemStructureError(f"{ew}: missing {key!r}")
        action = str(e["action"])
        if action not in _ACTIONS:
            raise SystemStructureError(f"{ew}: action {action!r} is not one of {', '.join(_ACTIONS)}")
        if action != "reset" and "value" not in e:
            raise SystemStructureError(f"{ew}: action {action} needs a 'value'")
        t = _finite(evaluate_number(e["time"], f"{ew} time"), f"{ew}: time")
        if t < 0:
            raise SystemStructureError(f"{ew}: time {t:g} s is negative")
        if t > MAX_EVENT_TIME:
            raise SystemStructureError(f"{ew}: time {t:g} s is beyond {MAX_EVENT_TIME:g} s")
        value = _finite(evaluate_number(e.get("value", 0.0), f"{ew} value"), f"{ew}: value")
        events.append(Event(t, str(e["model"]), str(e["variable"]), action, value))
    events.sort(key=lambda ev: ev.time)
    end = data.get("end")
    return Scenario(events, str(data.get("description", "")),
                    None if end is None else _finite(evaluate_number(end, f"{where}: end"), f"{where}: end"))


def _finite(value: float, where: str) -> float:
    if not math.isfinite(value):
        raise SystemStructureError(f"{where} {value!r} is not a finite number")
    return value


def load_scenario(path: Path) -> Scenario:
    """Read a scenario file (``.yaml``/``.yml``/``.json``).

    Raises
    ------
    SystemStructureError
        Missing file, invalid YAML/JSON, unknown action, missing fields.
    """
    if not path.exists():
        raise SystemStructureError(f"scenario file {path} does not exist")
    data = load_data(path, path.name)
    sc = _parse(data, path.name)
    sc.source = path
    return sc


class ScenarioRunner:
    """Applies a scenario's events to an execution (a manipulator, outside the step loop)."""

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self._next = 0
        self._ns: list[int] = []
        self._grid = (0, 1)  # the execution's (start_ns, h_ns)

    def start(self, execution: InputModifier) -> None:
        h, t0 = execution.h_ns, execution.start_ns
        # event times are absolute; each is rounded up to the next base step of the run's grid
        self._ns = [t0 + max(0, -(-(round(e.time * 1e9) - t0) // h)) * h for e in self.scenario.events]
        for e in self.scenario.events:
            execution.check_manipulable(e.target)
        self._next = 0
        self._grid = (t0, h)

    def next_step(self, step_index: int) -> int:
        """The step of the next event after ``step_index`` (see :class:`~.execution.Manipulator`)."""
        if self._next >= len(self._ns):
            return 2**62
        t0, h = self._grid
        return max(step_index + 1, (self._ns[self._next] - t0) // h)

    def before_step(self, execution: InputModifier) -> None:
        while self._next < len(self._ns) and self._ns[self._next] <= execution.t_ns:
            e = self.scenario.events[self._next]
            execution.manipulate(e.target, e.action, e.value)
            self._next += 1
