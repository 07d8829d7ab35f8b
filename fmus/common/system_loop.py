"""A whole co-simulation system as one FMU (``fuzzycosim export``).

The FMU carries the system's ``.ssp`` (its component FMUs inside) and a vendored copy of
the orchestrator; each ``do_step(t, h)`` advances the inner fixed-step execution by
``h / base_step`` base steps, in the system's own algorithm (Gauss-Seidel for the
paper scenarios). Its outputs are the system's chosen signals, named
``instance.variable``. The trajectory therefore equals the orchestrated run at the
same base step, whatever communication step the host uses (a multiple of the base
step). The inner FMUs are loaded in the host process through fmpy, so the host's
Python environment needs fmpy, lxml and PyYAML besides numpy and scipy.

Every parameter of every component is a parameter of the loop FMU, named
``instance.variable`` (start value: the system's, designed gains included; fixed ones
can be set before the end of initialization, tunable ones also between steps). The
FMU state (get/set, not serialization) is the whole inner system's state.

Each instance extracts the archive into a temporary folder ``fcs_loop_*``, removed when
the instance is terminated or freed (``fmi2Terminate``, ``fmi2FreeInstance``) and at the
latest when the process exits; a folder left by a process that was killed is removed by
the next process that extracts one.

Limitations: no inputs; the communication step must be a multiple of the system's base
step; the inner FMUs' log messages go to Python logging, not to the host's logger.
"""

from __future__ import annotations

import math
import weakref
from pathlib import Path
from typing import Any, ClassVar

from fuzzycosim.fmus.common.slave import FmuStepError, FuzzySlave

__all__ = ["SystemLoopSlave"]


def _release(execution: Any, work: Path) -> None:
    """Close an inner execution and remove its extracted archive and FMUs."""
    from fuzzycosim.orchestrator import scratch
    from fuzzycosim.orchestrator.fmu import release_images

    try:
        execution.close()
    finally:
        release_images(work)
        scratch.remove_dir(work)


class SystemLoopSlave(FuzzySlave):
    """Base of exported loops; subclasses set the class attributes below.

    Attributes
    ----------
    SYSTEM_SSP : str
        Name of the system archive inside ``resources/``.
    OUTPUTS : tuple of (name, unit, description)
        The system's outputs exposed by the FMU.
    PARAMETERS : tuple of (name, kind, unit, description, start, tunable)
        The components' parameters exposed by the FMU (``kind`` "Real" or "Integer").
    BASE_STEP : float
        The system's base step, s.
    """

    SYSTEM_SSP: ClassVar[str] = "system.ssp"
    OUTPUTS: ClassVar[tuple[tuple[str, str, str], ...]] = ()
    PARAMETERS: ClassVar[tuple[tuple[str, str, str, str, float, bool], ...]] = ()
    BASE_STEP: ClassVar[float] = 1e-3
    CAN_SAVE_STATE: ClassVar[bool] = True
    CAN_SERIALIZE_STATE: ClassVar[bool] = False  # the inner FMUs' states stay in memory
    EXTRA_PACKAGES: ClassVar[tuple[str, ...]] = ("orchestrator",)
    EXTRA_REQUIREMENTS: ClassVar[tuple[str, ...]] = ("fmpy",)

    def declare(self) -> None:
        for name, kind, unit, desc, start, tunable in self.PARAMETERS:
            self.parameter(name, start, unit if kind == "Real" else None, desc, kind=kind, tunable=tunable)
        for name, unit, desc in self.OUTPUTS:
            self.output(name, 0.0, unit, desc)
        self.execution: Any = None
        self._pushed: dict[str, float] = {}

    def setup(self) -> None:
        if self.execution is not None:
            return
        from fuzzycosim.orchestrator import scratch
        from fuzzycosim.orchestrator.execution import Execution
        from fuzzycosim.orchestrator.fmu import release_images
        from fuzzycosim.orchestrator.ssp import read_ssp

        if self.resources is None:
            raise FmuStepError("the FMU was instantiated without a resource location")
        work = scratch.make_dir("fcs_loop_")
        try:
            system = read_ssp(Path(self.resources) / self.SYSTEM_SSP, work)
            values = {p[0]: getattr(self, p[0]) for p in self.PARAMETERS}
            execution = Execution(system, work, stop_time=1e9 * system.step_size, parameter_overrides=values)
        except BaseException:
            release_images(work)
            scratch.remove_dir(work)
            raise
        # released at terminate, else when the slave is collected (fmi2FreeInstance drops
        # it) or at interpreter exit, whichever comes first; the callback holds no slave
        self._release = weakref.finalize(self, _release, execution, work)
        self.execution = execution
        self.execution.initialize()
        self._pushed = {p[0]: values[p[0]] for p in self.PARAMETERS if p[5]}

    def compute_outputs(self) -> None:
        if self.execution is None:
            self.setup()
        for name, _, _ in self.OUTPUTS:
            setattr(self, name, self.execution.get(name))

    def step(self, t: float, h: float) -> None:
        n = round(h / self.BASE_STEP)
        if n < 1 or not math.isclose(n * self.BASE_STEP, h, rel_tol=1e-9, abs_tol=1e-15):
            raise FmuStepError(
                f"communication step {h!r} s is not a multiple of the system's base step {self.BASE_STEP!r} s"
            )
        from fuzzycosim.orchestrator.errors import OrchestratorError

        try:
            for name, last in self._pushed.items():  # tunable parameters set since the last step
                value = getattr(self, name)
                if value != last:
                    self.execution.set_input(name, value)
                    self._pushed[name] = value
            for _ in range(n):
                self.execution.step()
        except OrchestratorError as exc:
            raise FmuStepError(f"inner system failed: {exc}") from exc
        self.compute_outputs()

    def internal_state(self) -> dict[str, Any]:
        if self.execution is None:
            return {}
        state = self.execution.save_state()
        # the inner FMUs' states are released when this state is dropped (fmi2FreeFMUstate)
        weakref.finalize(state, self.execution.free_fmu_states, state.fmu_states)
        return {"system": state, "pushed": dict(self._pushed)}

    def set_internal_state(self, state: dict[str, Any]) -> None:
        if "system" in state:
            if self.execution is None:
                self.setup()
            self.execution.restore_state(state["system"])
            self._pushed = dict(state["pushed"])

    def terminate(self) -> None:
        super().terminate()
        self.release()

    def release(self) -> None:
        """Close the inner system and remove its temporary folder (now; idempotent)."""
        release = getattr(self, "_release", None)
        self.execution = None
        if release is not None:
            release()
