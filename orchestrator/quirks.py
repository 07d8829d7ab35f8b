"""Workarounds for defects of foreign FMU runtimes, in one place, chosen per FMU.

The project's own FMUs (built with ``fuzzycosim build``) and FMUs from C tools need
none of the workarounds below: each instance gets its own logger callback, a library is
unloaded when its last instance is freed, any instance can be freed, and the process
exits normally. They differ in one respect, ``printf_messages``: an FMU's log message is
a printf format whose arguments ctypes cannot pass to Python, so messages of foreign FMUs
go through fmpy's formatting proxy (``fmpy.logging.addLoggerProxy``); the project's
runtime sends complete messages (``%`` doubled) and needs no proxy, whose one
process-wide target would otherwise be shared with the orchestrator copy inside an
exported loop.

FMUs whose binary is pythonfmu 0.7's prebuilt wrapper (pythonfmu's own builder, or
``fuzzycosim build --runtime pythonfmu``; recognised by ``generationTool``) need four
workarounds, each tested in ``tests/orchestrator/test_quirks.py``:

``shared_logger``
    The wrapper keeps the callback structure of the instance created last for all its
    instances; a per-instance structure freed with its instance would leave the
    library calling freed memory. One immortal structure serves every such instance
    and messages are routed by instance name.
``keep_loaded``
    Every pythonfmu FMU has the same SONAME, so the dynamic loader maps them onto one
    library; unloading it while the interpreter lives and loading it again corrupts
    the wrapper's state. Such libraries are never unloaded.
``leak_after_fatal``
    Freeing an instance whose Python side raised (reported ``fmi2Fatal``) corrupts the
    heap; such instances are leaked.
``exit_without_finalization``
    The wrapper destroys its static interpreter state twice at process exit (a C++
    static destructor, then its library destructor): a process that loaded one may
    abort after all work is done. :func:`exit_process` ends such a process with
    ``os._exit`` after flushing; the CLI calls it.
"""

from __future__ import annotations

import logging
import os
import sys
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

__all__ = ["NO_QUIRKS", "OWN_RUNTIME", "PYTHONFMU_WRAPPER", "RuntimeQuirks", "at_forced_exit", "exit_process",
           "loaded_quirks", "quirks_for"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class RuntimeQuirks:
    """What the master must do differently for one FMU runtime."""

    name: str
    printf_messages: bool = True
    shared_logger: bool = False
    keep_loaded: bool = False
    leak_after_fatal: bool = False
    exit_without_finalization: bool = False


NO_QUIRKS = RuntimeQuirks("standard")
OWN_RUNTIME = RuntimeQuirks("fuzzycosim FMI runtime", printf_messages=False)
PYTHONFMU_WRAPPER = RuntimeQuirks("pythonfmu 0.7 wrapper", shared_logger=True, keep_loaded=True,
                                  leak_after_fatal=True, exit_without_finalization=True)

_LOADED: set[RuntimeQuirks] = set()
_CLEANUPS: list[Callable[[], None]] = []


def at_forced_exit(fn: Callable[[], None]) -> None:
    """Register a cleanup that :func:`exit_process` runs (``os._exit`` skips ``atexit``)."""
    _CLEANUPS.append(fn)


def quirks_for(model_description: Any) -> RuntimeQuirks:
    """The quirks of an FMU's runtime, from its model description's ``generationTool``.

    Parameters
    ----------
    model_description : fmpy ModelDescription
        The FMU's model description.
    """
    tool = (getattr(model_description, "generationTool", None) or "").lower()
    if "fuzzycosim fmi runtime" in tool:
        quirks = OWN_RUNTIME
    elif "pythonfmu" in tool:
        quirks = PYTHONFMU_WRAPPER
    else:
        quirks = NO_QUIRKS
    if quirks is PYTHONFMU_WRAPPER and quirks not in _LOADED:
        logger.debug("%s: %s workarounds in use", getattr(model_description, "modelName", "?"), quirks.name)
    _LOADED.add(quirks)
    return quirks


def loaded_quirks() -> set[RuntimeQuirks]:
    """The quirks of every FMU runtime loaded in this process so far."""
    return set(_LOADED)


def exit_process(status: int) -> None:
    """End the process at once if an FMU runtime that cannot be torn down was loaded.

    Flushes logging and the standard streams, then ``os._exit(status)``; returns (and
    the caller exits normally) when no such runtime was loaded.
    """
    if not any(q.exit_without_finalization for q in _LOADED):
        return
    logging.shutdown()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    for fn in _CLEANUPS:
        fn()
    os._exit(status)
