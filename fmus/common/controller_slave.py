"""Shared stepping and state handling of the controller FMUs.

A controller FMU holds a controller object ``self.ctrl`` with ``adapt(h)``,
``get_state()`` and ``set_state(state)``, and computes its outputs in
``compute_outputs()``. Each step integrates the adaptation over ``[t, t + h]`` with the
signals sampled at ``t``, then computes the control for the next interval; a failure
restores the controller's state and is reported as fmi2Discard. A controller with
``snapshot()``/``restore(snap)`` (state held by reference, arrays replaced rather than
modified) is saved that way, without copies.
"""

from __future__ import annotations

from typing import Any

from fuzzycosim.controllers import ControllerError
from fuzzycosim.fmus.common.slave import FmuStepError, FuzzySlave

__all__ = ["ControllerSlave"]


class ControllerSlave(FuzzySlave):
    """Base of the controller FMUs (see the module docstring)."""

    ctrl: Any = None

    def step(self, t: float, h: float) -> None:
        ctrl = self.ctrl
        assert ctrl is not None
        cheap = hasattr(ctrl, "snapshot")
        saved = ctrl.snapshot() if cheap else ctrl.get_state()
        try:
            ctrl.adapt(h)
            self.compute_outputs()
        except (ControllerError, FmuStepError) as exc:
            if cheap:
                ctrl.restore(saved)
            else:
                ctrl.set_state(saved)
            raise FmuStepError(str(exc)) from exc

    def internal_state(self) -> dict[str, Any]:
        return {"ctrl": self.ctrl.get_state() if self.ctrl is not None else None}

    def set_internal_state(self, state: dict[str, Any]) -> None:
        if state["ctrl"] is None:
            self.ctrl = None
            return
        if self.ctrl is None:
            self.setup()
        self.ctrl.set_state(state["ctrl"])
