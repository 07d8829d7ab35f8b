"""A run folder: locked while a run writes into it, records replaced atomically.

One run at a time writes into a folder (:class:`RunFolder` holds an exclusive
``flock`` on ``<folder>/.lock``, released by the kernel when the process ends however it
ends, so a killed run never leaves a stale lock). Before the first step the previous
run's results and figures are removed and ``run.json`` says ``"status": "running"``;
at the end it is replaced in one ``rename`` by the final record. A folder therefore
never holds one run's record beside another run's rows.
"""

from __future__ import annotations

import errno
import json
import os
import stat
from collections.abc import Callable
from pathlib import Path
from typing import Any

from fuzzycosim.orchestrator.errors import OrchestratorError
from fuzzycosim.orchestrator.safeio import (
    UnsafePathError,
    make_folder,
    open_new,
    overwrite_in_place,
    read_limited,
    write_atomic,
)

__all__ = ["FolderInUseError", "RunFolder", "UnsafePathError", "make_folder", "on_running", "open_new",
           "read_limited", "write_json_atomic"]

LOCK_NAME = ".lock"

_ON_RUNNING: list[Callable[[Path], None]] = []


def on_running(hook: Callable[[Path], None]) -> None:
    """Call ``hook(folder)`` whenever a run folder's ``run.json`` says ``running``
    (:mod:`fuzzycosim.supervisor` learns the folder of the run it watches)."""
    if hook not in _ON_RUNNING:
        _ON_RUNNING.append(hook)


class FolderInUseError(OrchestratorError):
    """Another run holds the output folder."""


def write_json_atomic(path: Path, data: dict[str, Any]) -> None:
    """Write ``data`` as JSON to ``path`` through a new temporary file and ``os.replace``:
    a reader sees the old file or the new one, never a part; a link at ``path`` or at the
    temporary name is replaced, never followed (:func:`~fuzzycosim.orchestrator.safeio.write_atomic`)."""
    write_atomic(Path(path), json.dumps(data, indent=2, default=str) + "\n")


def _open_lock(path: Path) -> int:
    """Open (create) the lock file ``path`` without following a link: a link or anything but
    a regular file of one name planted there is removed and the lock file made anew."""
    flags = os.O_RDWR | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_NONBLOCK", 0)
    for _ in range(3):
        try:
            fd = os.open(path, flags | os.O_CREAT, 0o644)
        except OSError as exc:
            if exc.errno not in (errno.ELOOP, errno.ENXIO, errno.EISDIR, errno.ENOTDIR):
                raise
            if stat.S_ISDIR(os.lstat(path).st_mode):
                raise UnsafePathError(f"{path} is a folder, not the run's lock file") from None
            os.unlink(path)  # a planted symbolic link (or socket): removed, the target untouched
            continue
        st = os.fstat(fd)
        if stat.S_ISREG(st.st_mode) and st.st_nlink == 1:
            os.set_blocking(fd, True)
            return fd
        os.close(fd)  # a FIFO, a device or a hard link to another file: replaced
        os.unlink(path)
    raise UnsafePathError(f"{path}: cannot make the run's lock file (something keeps replacing it)")


class RunFolder:
    """The output folder of one run.

    Parameters
    ----------
    path : Path
        The folder (created if missing; a symbolic link there is refused).
    what : str
        Who holds it, for the message of a second one (``run``, ``sweep``).

    Raises
    ------
    FolderInUseError
        If another process holds the folder.
    OrchestratorError
        If the folder cannot be created or written (a file of that name, no permission).
    """

    def __init__(self, path: Path, what: str = "run") -> None:
        self.path = Path(path)
        self._fd: int | None = None
        make_folder(self.path, "output folder")
        try:
            fd = _open_lock(self.path / LOCK_NAME)
        except OSError as exc:
            raise OrchestratorError(f"cannot write into the output folder {self.path}: "
                                    f"{exc.strerror or exc}") from None
        try:
            import fcntl
        except ImportError:  # pragma: no cover - Windows: no advisory locks; runs are not guarded
            fcntl = None
        if fcntl is not None:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                holder = os.read(fd, 64).decode("ascii", "replace").strip() or "?"
                os.close(fd)
                raise FolderInUseError(
                    f"output folder {self.path} is in use by another {what} (process {holder}); "
                    "choose another --out or wait for it to finish"
                ) from None
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        self._fd = fd

    def clear_previous(self) -> None:
        """Remove the previous run's ``results.csv``, figures and ``run.json``."""
        old = self.path / "run.json"
        names = {"results.csv", "run.json"}
        try:
            record = json.loads(read_limited(old, 64 << 20))
            names.update(str(p) for p in record.get("plots") or [])
        except (OrchestratorError, ValueError, AttributeError):
            pass
        for name in names:
            if Path(name).name == name:  # plain names only: a record read back is not trusted
                (self.path / name).unlink(missing_ok=True)

    def write_record(self, info: dict[str, Any]) -> None:
        """Write ``run.json`` atomically (a record saying ``running`` is announced to the
        :func:`on_running` hooks: a supervising parent records a crash there)."""
        path = self.path / "run.json"
        try:
            write_json_atomic(path, info)
        except OSError as exc:  # a full disk: the record in the blocks of the one it replaces
            if exc.errno not in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG) or not overwrite_in_place(
                    path, json.dumps(info, indent=2, default=str) + "\n"):
                raise
        if info.get("status") == "running":
            for hook in _ON_RUNNING:
                hook(self.path)

    def release(self) -> None:
        """Release the lock (also released when the process ends)."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> RunFolder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()
