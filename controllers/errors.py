"""Typed exceptions of the controller mathematics.

All errors raised deliberately by :mod:`controllers` derive from
:class:`ControllerError`, so a caller (an FMU's ``do_step``, a test) can catch the whole
family with one ``except`` clause and still tell a configuration mistake
(:class:`ParameterError`) from a failed gain synthesis (:class:`DesignError`).
"""

from __future__ import annotations

__all__ = ["ControllerError", "DesignError", "ParameterError"]


class ControllerError(Exception):
    """Base class of every error raised by the controller package.

    Raised directly for run-time signal problems, e.g. a non-finite measurement
    (``"input x[0] is not finite (nan)"``) or an update requested before any control
    signal was computed.
    """


class DesignError(ControllerError):
    """A gain synthesis failed: LMI infeasible, solver failure or failed numeric check.

    The message is one line naming the problem and, where possible, a remedy, e.g.
    ``"LMI (15) infeasible for rho1=14: solver status infeasible; try a smaller rho1
    or smaller Q"``.
    """


class ParameterError(ControllerError, ValueError):
    """Invalid configuration; the message names the parameter and says why."""
