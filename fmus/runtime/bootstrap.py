"""Python half of the FMU runtime: what the C layer (``runtime_core.h``) calls by name.

The C layer reads this file from the FMU's ``resources/`` folder, compiles it and
executes it as a module of its own (``<entry>__runtime``) once per FMU and process.
It must import nothing but the standard library: it runs before anything else of the
FMU, in whatever interpreter hosts it.

Functions
---------
load_class(entry, path)
    Import the FMU's entry module (``resources/<entry>.py``) once per process and return
    its slave class (``SLAVE_CLASS``).
describe(exc)
    One line for the FMU's log: exception type, message and the innermost frame.
drain(queue)
    Empty a slave's log queue into ``(status, category, message)`` tuples.
"""

from __future__ import annotations

import importlib.util
import os
import sys
import threading

__all__ = ["describe", "drain", "load_class"]


def load_class(entry: str, path: str) -> type:
    """The slave class of the entry module ``entry`` at ``path`` (imported once per process).

    Parameters
    ----------
    entry : str
        Module name of the entry module (unique per FMU and source version).
    path : str
        File of the entry module.
    """
    # one lock for every FMU of the process (sys outlives this module, which each FMU has
    # its own of): instances of one FMU created on two host threads at once import the
    # entry module once, and neither sees it half executed
    with sys.__dict__.setdefault("_fuzzycosim_runtime_import_lock", threading.RLock()):
        module = sys.modules.get(entry)
        if module is None:
            spec = importlib.util.spec_from_file_location(entry, path)
            if spec is None or spec.loader is None:
                raise ImportError(f"cannot load the FMU's entry module {path}")
            module = importlib.util.module_from_spec(spec)
            sys.modules[entry] = module
            try:
                spec.loader.exec_module(module)
            except BaseException:
                del sys.modules[entry]
                raise
        return module.SLAVE_CLASS


def describe(exc: BaseException) -> str:
    """``Type: message (at file:line in function)`` of the innermost frame of ``exc``."""
    tb = exc.__traceback__
    last = None
    while tb is not None:
        last, tb = tb, tb.tb_next
    where = ""
    if last is not None:
        code = last.tb_frame.f_code
        where = f" (at {os.path.basename(code.co_filename)}:{last.tb_lineno} in {code.co_name})"
    text = str(exc)
    return f"{type(exc).__name__}: {text}{where}" if text else f"{type(exc).__name__}{where}"


def drain(queue: list) -> list[tuple[int, str, str]]:
    """Take every message out of a slave's log queue (pythonfmu ``LogMsg`` objects)."""
    items = [(int(m.status), str(m.category), str(m.msg)) for m in queue]
    del queue[:]
    return items
