"""A run folder: locked while a run writes into it, records replaced atomically.

One run at a time writes into a folder (:class:`RunFolder` holds an exclusive
``flock`` on ``<folder>/.lock``, released by the kernel when the process ends however it
ends, so a killed run never leaves a stale lock). Before the first step the previous
run's results and figures are removed and ``run.json`` says ``"status": "running"``;
at the end it is replaced in one ``rename`` by the final record. A folder therefore
never holds one run's record beside another run's rows.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from fuzzycosim.orchestrator.errors import OrchestratorError

__all__ = ["FolderInUseError", "RunFolder", "write_json_atomic"]

LOCK_NAME = ".lock"


class FolderInUseError(OrchestratorError):
    """Another run holds the output folder."""


def write_json_atomic(path: Path, data: dict[str, Any]) -> None:
    """Write ``data`` as JSON to ``path`` through a temporary file and ``os.replace``:
    a reader sees the old file or the new one, never a part."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(json.dumps(data, indent=2, default=str) + "\n")
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


class RunFolder:
    """The output folder of one run.

    Parameters
    ----------
    path : Path
        The folder (created if missing).

    Raises
    ------
    FolderInUseError
        If another process holds the folder.
    OrchestratorError
        If the folder cannot be created or written (a file of that name, no permission).
    """

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self._fd: int | None = None
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            fd = os.open(self.path / LOCK_NAME, os.O_RDWR | os.O_CREAT, 0o644)
        except FileExistsError:
            raise OrchestratorError(f"output folder {self.path} exists and is not a folder") from None
        except NotADirectoryError:
            raise OrchestratorError(f"output folder {self.path}: a part of the path is a file") from None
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
                    f"output folder {self.path} is in use by another run (process {holder}); "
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
            record = json.loads(old.read_text())
            names.update(str(p) for p in record.get("plots") or [])
        except (OSError, ValueError, AttributeError):
            pass
        for name in names:
            if Path(name).name == name:  # plain names only: a record read back is not trusted
                (self.path / name).unlink(missing_ok=True)

    def write_record(self, info: dict[str, Any]) -> None:
        """Write ``run.json`` atomically."""
        write_json_atomic(self.path / "run.json", info)

    def release(self) -> None:
        """Release the lock (also released when the process ends)."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> RunFolder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()
