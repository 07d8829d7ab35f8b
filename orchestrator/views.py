"""What observers and manipulators see of a running execution.

An observer (recording, progress, pacing) gets an :class:`ExecutionView`: the clock, the
output names and a read-only vector of the current output values, no way to change the
run. A manipulator (a scenario) gets an :class:`InputModifier`: the clock and the input
manipulations (override, bias, reset) of libcosim's manipulator interface, no access to
the instances. Both are handed out by :class:`~.execution.Execution`; user code that
drives the execution itself keeps the full step API.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np

__all__ = ["ExecutionView", "InputModifier"]


class _Clock:
    def __init__(self, execution: Any) -> None:  # an Execution (which imports this module)
        self._ex = execution

    @property
    def t_ns(self) -> int:
        """Simulation time, integer nanoseconds."""
        return self._ex.t_ns

    @property
    def time(self) -> float:
        """Simulation time, s."""
        return self._ex.time

    @property
    def step_index(self) -> int:
        """Base steps taken."""
        return self._ex.step_index

    @property
    def n_steps(self) -> int:
        """Base steps of the whole run."""
        return self._ex.n_steps

    @property
    def h_ns(self) -> int:
        """Base step, integer nanoseconds."""
        return self._ex.h_ns

    @property
    def step_size(self) -> float:
        """Base step, s."""
        return self._ex.step_size

    @property
    def stop_time(self) -> float:
        """Stop time, s."""
        return self._ex.stop_time

    @property
    def start_time(self) -> float:
        """Start time, s (the first step begins here)."""
        return self._ex.start_time

    @property
    def start_ns(self) -> int:
        """Start time, integer nanoseconds."""
        return self._ex.start_ns


class ExecutionView(_Clock):
    """Read-only view of an execution, for observers.

    Parameters
    ----------
    execution : Execution
        The execution viewed.
    """

    @property
    def period(self) -> int:
        """Base steps of one schedule period (in which every component steps at least once)."""
        return int(self._ex.schedule.period)

    def output_names(self) -> list[str]:
        """Every output of every component, as ``instance.variable``."""
        return self._ex.output_names()

    def output_type(self, ref: str) -> str:
        """FMI type of the output ``instance.variable`` (Real, Integer, Enumeration, Boolean, String)."""
        return self._ex.slot_types[self._ex.slot(ref)]

    def text(self, index: float) -> str:
        """The String value a String output's slot holds (its index in the run's table)."""
        return self._ex.strings[index]

    def slot(self, ref: str) -> int:
        """Index in :attr:`values` of the output ``instance.variable``."""
        return self._ex.slot(ref)

    @property
    def values(self) -> np.ndarray:
        """Current value of every output, shape (n_slots,), read-only."""
        v = self._ex.values.view()
        v.flags.writeable = False
        return v

    def get(self, ref: str) -> float:
        """Current value of one output."""
        return self._ex.get(ref)

    def describe(self, refs: Iterable[str]) -> dict[str, dict[str, str]]:
        """Unit and description of outputs (from the model descriptions)."""
        return self._ex.describe(refs)


class InputModifier(_Clock):
    """The input manipulations of an execution, for manipulators (scenarios).

    Parameters
    ----------
    execution : Execution
        The execution manipulated.
    """

    def check_manipulable(self, ref: str) -> None:
        """Raise :class:`SystemStructureError` unless ``ref`` is a Real, Integer, Enumeration or Boolean input."""
        self._ex.check_manipulable(ref)

    def manipulate(self, ref: str, action: str, value: float = 0.0) -> None:
        """Apply ``override``, ``bias`` or ``reset`` to the input ``ref`` from the next step."""
        self._ex.manipulate(ref, action, value)

    def override(self, ref: str, value: float) -> None:
        """The input receives ``value`` instead of its connection's value."""
        self._ex.manipulate(ref, "override", value)

    def bias(self, ref: str, value: float) -> None:
        """``value`` is added to what the input receives."""
        self._ex.manipulate(ref, "bias", value)

    def reset(self, ref: str) -> None:
        """Remove the override and the bias of the input."""
        self._ex.manipulate(ref, "reset")
