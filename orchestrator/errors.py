"""Typed errors of the orchestrator; every message is one line a user can act on."""

from __future__ import annotations

from collections.abc import Sequence

__all__ = [
    "OrchestratorError",
    "ConfigurationError",
    "SystemStructureError",
    "FMUError",
    "AlgebraicLoopError",
]


class OrchestratorError(Exception):
    """Base class of every error the orchestrator raises on purpose.

    The message is kept on one line: line breaks that user input carries into it (a
    key or a name read from a file) are shown as ``\\n``.
    """

    def __str__(self) -> str:
        text = super().__str__()
        return text.replace("\r", "\\r").replace("\n", "\\n") if ("\n" in text or "\r" in text) else text


class ConfigurationError(OrchestratorError):
    """A run option is invalid (step <= 0, stop time not a multiple of the step, ...)."""


class SystemStructureError(OrchestratorError):
    """A system definition is invalid (unknown FMU, variable, component, bad value)."""


class FMUError(OrchestratorError):
    """An FMI call returned a status worse than warning.

    Attributes
    ----------
    instance : str
        Component (instance) name.
    function : str
        FMI function, e.g. ``fmi2DoStep``.
    status : int
        FMI status code (2 discard, 3 error, 4 fatal).
    time : float or None
        Simulation time of the call, s.
    log : list of str
        Messages the FMU logged for this instance.
    """

    STATUS = {0: "ok", 1: "warning", 2: "discard", 3: "error", 4: "fatal", 5: "pending"}

    def __init__(
        self,
        instance: str,
        function: str,
        status: int,
        time: float | None = None,
        log: Sequence[str] = (),
    ) -> None:
        self.instance = instance
        self.function = function
        self.status = status
        self.time = time
        self.log = list(log)
        where = f" at t = {time:.9g} s" if time is not None else ""
        # the FMU's own error lines say why; pythonfmu's generic "Fatal py exception"
        # line after them does not
        errors = [m for m in self.log if m.startswith("[ERROR]")]
        chosen = errors[-1] if errors else (self.log[-1] if self.log else "")
        chosen = " ".join(chosen.split())
        last = f": {chosen}" if chosen else ""
        super().__init__(
            f"{instance}: {function} returned {self.STATUS.get(status, status)}{where}{last}"
        )


class AlgebraicLoopError(OrchestratorError):
    """Connections with direct feedthrough form a cycle.

    Attributes
    ----------
    variables : list of str
        The ``instance.variable`` names around the loop.
    """

    def __init__(self, variables: Sequence[str], hint: str = "") -> None:
        self.variables = list(variables)
        self.hint = hint
        msg = "algebraic loop through " + " -> ".join(self.variables)
        super().__init__(msg + (f"; {hint}" if hint else ""))
