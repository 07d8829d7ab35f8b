"""A run whose FMU may crash the process: the simulation in a child, a parent that records.

An FMU's binary runs inside the process that loads it: a segmentation fault, an
``abort()`` or an ``exit(3)`` in it ends the run before any ``finally`` block, leaving
``run.json`` saying ``running`` and nothing on stderr. ``fuzzycosim run`` therefore runs
the command in a forked child (:func:`supervise`; libcosim's proxy FMUs and OMSimulator
isolate FMUs in other processes for the same reason, one child per run is the simplest
form). The parent only waits: it forwards the signals that end a run, and when the child
ended without writing its record it replaces ``run.json`` by one with
``status: "crashed"``, the signal or exit status and the FMUs' last log lines, prints one
line and exits with ``128 + signal`` (or the child's own status).

The child tells the parent its output folder and its FMUs' last log lines through an
anonymous shared memory page (no pipe, no thread; read only once the child is gone), so a
run that logs at every step costs a memory copy per line. The Python API
(:func:`fuzzycosim.run`) stays in-process.
"""

from __future__ import annotations

import ctypes
import json
import mmap
import os
import signal
import struct
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = ["CRASH_LOG_LINES", "last_time", "note_folder", "note_log", "supervise"]

#: FMU log lines kept for a crash record (the last ones)
CRASH_LOG_LINES = 20
_SLOT = 1024  # bytes per log line kept (longer lines are cut)
_FOLDER = 4096  # bytes of the output folder's path
_HEAD = struct.Struct("<Q")  # lines written so far
_SIZE = _FOLDER + _HEAD.size + CRASH_LOG_LINES * _SLOT

_SHARED: list[mmap.mmap] = []  # the child's view of the page, once supervised


def note_folder(path: Path) -> None:
    """Tell the supervising parent (if any) the output folder whose ``run.json`` says running."""
    if not _SHARED:
        return
    raw = os.fsencode(os.path.abspath(path))[: _FOLDER - 1]
    _SHARED[0][:_FOLDER] = raw + bytes(_FOLDER - len(raw))


def note_log(instance: str, line: str) -> None:
    """Keep an FMU log line for a crash record (the last :data:`CRASH_LOG_LINES`)."""
    if not _SHARED:
        return
    mm = _SHARED[0]
    (n,) = _HEAD.unpack_from(mm, _FOLDER)
    raw = f"{instance}: {line}".encode("utf-8", "replace")[: _SLOT - 2]
    off = _FOLDER + _HEAD.size + (n % CRASH_LOG_LINES) * _SLOT
    mm[off:off + 2] = len(raw).to_bytes(2, "little")
    mm[off + 2:off + 2 + len(raw)] = raw
    _HEAD.pack_into(mm, _FOLDER, n + 1)


def _read_shared(mm: mmap.mmap) -> tuple[Path | None, list[str]]:
    folder = bytes(mm[:_FOLDER]).split(b"\0", 1)[0]
    (n,) = _HEAD.unpack_from(mm, _FOLDER)
    lines = []
    for i in range(max(0, n - CRASH_LOG_LINES), n):
        off = _FOLDER + _HEAD.size + (i % CRASH_LOG_LINES) * _SLOT
        size = int.from_bytes(mm[off:off + 2], "little")
        lines.append(bytes(mm[off + 2:off + 2 + size]).decode("utf-8", "replace"))
    return (Path(os.fsdecode(folder)) if folder else None), lines


def _die_with_parent() -> None:
    """Linux: the child gets ``SIGKILL`` when the parent ends (a ``kill -9`` of the command
    ends the run as before, instead of leaving it running unsupervised)."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGKILL, 0, 0, 0)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):  # pragma: no cover - not Linux
        pass


def last_time(results: Path) -> float | None:
    """The time of the last whole row of a ``results.csv`` (None if there is none)."""
    try:
        with open(results, "rb") as fh:
            fh.seek(max(0, os.fstat(fh.fileno()).st_size - 65536))
            tail = fh.read().split(b"\n")
    except OSError:
        return None
    for line in reversed(tail[:-1]):  # the text after the last newline is not a whole row
        try:
            return float(line.split(b",", 1)[0])
        except ValueError:
            continue
    return None


def _describe(status: int) -> tuple[str, dict[str, Any], int]:
    """The words, the record's ``exit`` entry and the exit status of a child's wait status."""
    if os.WIFSIGNALED(status):
        sig = os.WTERMSIG(status)
        try:
            name = signal.Signals(sig).name
        except ValueError:
            name = f"signal {sig}"
        what = signal.strsignal(sig) or name
        return f"killed by {name} ({what.lower()})", {"signal": name, "signal_number": sig}, 128 + sig
    code = os.waitstatus_to_exitcode(status)
    return f"ended with exit status {code}", {"exit_status": code}, code


def _record_crash(folder: Path, pid: int, words: str, exit_info: dict[str, Any], log: list[str]) -> str | None:
    """Replace ``run.json`` (still ``running`` for the child ``pid``) by the crash record; return
    the simulated time reached, as text, or None when the record was not the child's."""
    from fuzzycosim.orchestrator.errors import OrchestratorError
    from fuzzycosim.orchestrator.safeio import read_limited
    from fuzzycosim.runfolder import RunFolder, write_json_atomic

    try:
        record = json.loads(read_limited(folder / "run.json", 64 << 20))
    except (OrchestratorError, ValueError):
        return None
    if not isinstance(record, dict) or record.get("status") != "running" or record.get("pid") != pid:
        return None
    try:
        lock = RunFolder(folder)  # the child's lock went with it; a new run may hold the folder
    except OrchestratorError:
        return None
    try:
        t = last_time(folder / "results.csv")
        at = f" after t = {t:g} s" if t is not None else " before the first recorded step"
        record.update(status="crashed", error=f"the simulation process {words}{at} (inside an FMU's binary?)",
                      exit=exit_info, simulated_time_s=t, fmu_log=log)
        record.pop("pid", None)
        write_json_atomic(folder / "run.json", record)
    except OSError:
        return None
    finally:
        lock.release()
    return at


def supervise(body: Callable[[], int], debug: bool = False) -> int:
    """Run ``body`` (a command; returns its exit status) in a forked child and wait for it.

    Parameters
    ----------
    body : callable
        The command, as run in-process; its return value is the child's exit status.
    debug : bool
        Keep Python's fault handler in the child (a crash also prints the Python stack).

    Returns
    -------
    int
        The child's exit status, or ``128 + signal`` when a signal killed it.
    """
    if not hasattr(os, "fork"):  # pragma: no cover - Windows: in-process
        return body()
    mm = mmap.mmap(-1, _SIZE, flags=mmap.MAP_SHARED)
    for stream in (sys.stdout, sys.stderr):
        stream.flush()
    # the parent takes the signals that end a run synchronously (blocked from before the fork,
    # so none runs its handlers); the child restores the mask
    watched = {signal.SIGCHLD, *(s for s in (signal.SIGINT, *_terminating()) if signal.getsignal(s) != signal.SIG_IGN)}
    mask = signal.pthread_sigmask(signal.SIG_BLOCK, watched)
    pid = os.fork()
    if pid == 0:  # the child: the command, then out without the parent's atexit handlers
        _die_with_parent()
        _SHARED.append(mm)
        status = 70
        try:
            signal.pthread_sigmask(signal.SIG_SETMASK, mask)
            if debug:  # the Python stack of a crash as well (the parent reports it in one line)
                import faulthandler

                faulthandler.enable(file=sys.stderr, all_threads=False)
            from fuzzycosim.orchestrator import fmu
            from fuzzycosim.runfolder import on_running

            fmu.add_log_tap(note_log)
            on_running(note_folder)
            status = body()
        except SystemExit as exc:
            status = exc.code if isinstance(exc.code, int) else 1
        finally:
            _child_exit(status)
    try:
        status = _wait(pid, watched)
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)
    from fuzzycosim.orchestrator.scratch import sweep_orphans

    sweep_orphans()  # the temporary folders of a child that crashed
    folder, log = _read_shared(mm)
    mm.close()
    words, exit_info, code = _describe(status)
    crashed = os.WIFSIGNALED(status) and os.WTERMSIG(status) != signal.SIGKILL
    at = _record_crash(folder, pid, words, exit_info, log) if folder is not None else None
    if at is not None:
        print(f"fuzzycosim: error: the simulation process {words}{at}; run.json says crashed "
              f"({folder / 'run.json'})", file=sys.stderr)
    elif crashed or (os.WIFEXITED(status) and code not in _OWN_STATUSES and code < 128):
        print(f"fuzzycosim: error: the simulation process {words}", file=sys.stderr)
    return code


_OWN_STATUSES = (0, 1, 2, 70, 130, 141)  # what the command itself ends with (128 + signal aside)
_SI_KERNEL = 0x80  # si_code of a signal the kernel generated (a terminal's Ctrl-C to its foreground group)


def _wait(pid: int, watched: set[int]) -> int:
    """Wait for the child ``pid``; pass on to it each watched signal a process sent to the
    parent (``kill``, a batch system). A terminal's Ctrl-C or a closed terminal reaches the
    whole foreground group, the child included, and is not sent twice."""
    while True:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            return status
        info = signal.sigtimedwait(watched, 0.5)
        if info is None or info.si_signo == signal.SIGCHLD or info.si_code == _SI_KERNEL:
            continue
        try:
            os.kill(pid, info.si_signo)
        except ProcessLookupError:
            pass


def _terminating() -> tuple[int, ...]:
    from fuzzycosim.orchestrator.scratch import TERMINATING

    return TERMINATING


def _child_exit(status: int) -> None:
    """End the child: flush, remove its temporary folders, ``os._exit`` (the parent's
    ``atexit`` handlers and an FMU runtime's static destructors are not the child's)."""
    import logging

    from fuzzycosim.orchestrator import scratch

    try:
        logging.shutdown()
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError):
                pass
        scratch.cleanup()
    finally:
        os._exit(status)
