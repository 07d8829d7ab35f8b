"""Temporary folders of a process: created in one place, removed on every exit path.

Extracted ``.ssp`` archives, extracted FMUs and spilled recordings live in folders made
by :func:`make_dir`. They are removed by :func:`remove_dir` when their owner is done,
and whatever is left is removed at interpreter exit (``atexit``), at a forced exit
(:func:`orchestrator.quirks.exit_process`, which skips ``atexit``) and on ``SIGTERM``
once :func:`install_signal_cleanup` has been called (the command line does): the run
then ends as on Ctrl-C, with its record written.
"""

from __future__ import annotations

import atexit
import logging
import os
import shutil
import signal
import tempfile
import threading
from pathlib import Path
from types import FrameType

from . import quirks

__all__ = ["TERMINATING", "cleanup", "exit_status", "install_signal_cleanup", "live_dirs", "make_dir", "remove_dir",
           "sweep_orphans", "terminated", "termination_signal"]

logger = logging.getLogger(__name__)

_DIRS: list[Path] = []
_OWNERS: dict[Path, int] = {}
_LOCK = threading.Lock()
_SWEPT = False


def make_dir(prefix: str) -> Path:
    """A new temporary folder ``<tmp>/<prefix>XXXX``, removed at the latest when the process exits.

    Beside it, ``<folder>.owner`` stays locked (``flock``) while this process lives; the
    first call of a process removes the folders whose owner died without cleaning up
    (``SIGKILL``, power loss), so they do not pile up.
    """
    global _SWEPT
    if not _SWEPT:
        _SWEPT = True
        _sweep_orphans()
    path = Path(tempfile.mkdtemp(prefix=prefix))
    with _LOCK:
        _DIRS.append(path)
        fd = _hold(path)
        if fd is not None:
            _OWNERS[path] = fd
    return path


def _hold(path: Path) -> int | None:
    try:
        import fcntl
    except ImportError:  # pragma: no cover - Windows: no orphan sweeping
        return None
    try:
        fd = os.open(f"{path}.owner", os.O_RDWR | os.O_CREAT, 0o600)
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return None
    return fd


def _sweep_orphans() -> None:
    """Remove ``fcs_*`` folders of the temporary folder whose owner lock is free (owner dead)."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover
        return
    for owner in Path(tempfile.gettempdir()).glob("fcs_*.owner"):
        try:
            fd = os.open(owner, os.O_RDWR)
        except OSError:
            continue
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            continue  # alive
        try:
            shutil.rmtree(str(owner)[: -len(".owner")], ignore_errors=True)
            owner.unlink(missing_ok=True)
            logger.debug("removed %s of a process that ended without cleaning up", owner.stem)
        finally:
            os.close(fd)


def sweep_orphans() -> None:
    """Remove now the temporary folders of processes that ended without cleaning up (a
    supervised run's child that crashed, :mod:`fuzzycosim.supervisor`)."""
    _sweep_orphans()


def remove_dir(path: Path) -> None:
    """Remove a folder made by :func:`make_dir` (now, not at exit)."""
    with _LOCK:
        if path in _DIRS:
            _DIRS.remove(path)
        fd = _OWNERS.pop(path, None)
    shutil.rmtree(path, ignore_errors=True)
    _release(path, fd)


def _release(path: Path, fd: int | None) -> None:
    Path(f"{path}.owner").unlink(missing_ok=True)
    if fd is not None:
        os.close(fd)


def live_dirs() -> list[Path]:
    """The temporary folders not removed yet."""
    with _LOCK:
        return list(_DIRS)


def cleanup() -> None:
    """Remove every temporary folder of the process."""
    with _LOCK:
        dirs = list(_DIRS)
        _DIRS.clear()
        owners = dict(_OWNERS)
        _OWNERS.clear()
    for d in dirs:
        shutil.rmtree(d, ignore_errors=True)
        _release(d, owners.get(d))


atexit.register(cleanup)
quirks.at_forced_exit(cleanup)


#: the signals that end a run as ``SIGTERM`` does: record written, temporary folders removed
#: (``SIGHUP``: the terminal closed; ``SIGQUIT``: Ctrl-\\; ``SIGUSR1``: batch systems' warning)
TERMINATING = tuple(getattr(signal, n) for n in ("SIGTERM", "SIGHUP", "SIGQUIT", "SIGUSR1") if hasattr(signal, n))

_TERMINATED: list[int] = [0]  # the signal number once one of TERMINATING arrived


def _on_sigterm(signum: int, frame: FrameType | None) -> None:  # noqa: ARG001
    first = not _TERMINATED[0]
    _TERMINATED[0] = _TERMINATED[0] or signum
    if first:
        # unwind as Ctrl-C does: the FMU runtime hands a KeyboardInterrupt raised inside an
        # FMU's Python code back to the host, any other exception would become an FMU error
        raise KeyboardInterrupt(f"terminated ({signal.Signals(signum).name})")


def terminated() -> bool:
    """True once the process received ``SIGTERM`` (or another of :data:`TERMINATING`, with
    :func:`install_signal_cleanup`)."""
    return bool(_TERMINATED[0])


def termination_signal() -> str | None:
    """The name of the signal that ended the process (``"SIGTERM"``), or None."""
    return signal.Signals(_TERMINATED[0]).name if _TERMINATED[0] else None


def exit_status(interrupted: int = 130) -> int:
    """The exit status of an interrupted command: 128 + the signal's number (143 for
    ``SIGTERM``), ``interrupted`` (130) for Ctrl-C."""
    return 128 + _TERMINATED[0] if _TERMINATED[0] else interrupted


def install_signal_cleanup() -> None:
    """Turn ``SIGTERM``, ``SIGHUP``, ``SIGQUIT`` and ``SIGUSR1`` into a ``KeyboardInterrupt``
    in the main thread (and mark the process :func:`terminated`), so that ``finally`` blocks,
    the run's record and ``atexit`` run (the default action ends the process without any of
    them). A signal the process inherited as ignored (``nohup``) stays ignored."""
    if threading.current_thread() is threading.main_thread():
        for sig in TERMINATING:
            if sig != signal.SIGTERM and signal.getsignal(sig) == signal.SIG_IGN:
                continue
            signal.signal(sig, _on_sigterm)
