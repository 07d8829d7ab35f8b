"""Files written and read without trusting what is already on disk.

An output folder may be reused, shared or prepared by someone else: a symbolic link
planted at ``results.csv`` or ``.lock`` must not make a run truncate the file it points
to, and a link planted where a folder is expected (``compare/``, ``runs/``) must not
carry the run's files elsewhere. Every file a run, a sweep or a figure writes is opened
here: :func:`open_new` removes whatever is at the name (a link is removed, never
followed) and creates the file exclusively with ``O_NOFOLLOW``; :func:`write_atomic`
writes through such a temporary file and ``rename`` (which replaces a link itself);
:func:`make_folder` refuses a link or a non-folder where a folder is expected.

Files given as input (a scenario, a sweep specification, a system file) are read with
:func:`read_limited`: a regular file only (``/dev/zero``, a FIFO or a device are
refused without blocking) and never more than the limit plus one byte.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path
from typing import IO, Any

from .errors import OrchestratorError

__all__ = ["UnsafePathError", "check_regular", "make_folder", "open_new", "overwrite_in_place", "read_limited",
           "write_atomic"]

_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)
_CLOEXEC = getattr(os, "O_CLOEXEC", 0)
_NONBLOCK = getattr(os, "O_NONBLOCK", 0)


class UnsafePathError(OrchestratorError):
    """A symbolic link or a special file where the run expects its own file or folder."""


def make_folder(path: Path, what: str = "folder") -> Path:
    """Create ``path`` (and its parents) if missing; refuse a symbolic link or a non-folder.

    Parameters
    ----------
    path : Path
        The folder.
    what : str
        Its role in the error message ("output folder", ...).

    Raises
    ------
    UnsafePathError
        ``path`` is a symbolic link (to anything), or exists and is not a folder.
    OrchestratorError
        It cannot be created (no permission, a part of the path is a file).
    """
    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        pass  # checked below: a file, or a link to a file
    except NotADirectoryError:
        raise OrchestratorError(f"{what} {path}: a part of the path is a file") from None
    except OSError as exc:
        raise OrchestratorError(f"cannot write into the {what} {path}: {exc.strerror or exc}") from None
    try:
        st = os.lstat(path)
    except OSError as exc:
        raise OrchestratorError(f"cannot write into the {what} {path}: {exc.strerror or exc}") from None
    if stat.S_ISLNK(st.st_mode):
        raise UnsafePathError(f"{what} {path} is a symbolic link; refusing to write through it "
                              "(give the real folder)")
    if not stat.S_ISDIR(st.st_mode):
        raise OrchestratorError(f"{what} {path} exists and is not a folder")
    return path


def _remove(path: Path) -> None:
    """Remove the name ``path`` if it is anything but a folder (a link is removed, not followed)."""
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return
    if stat.S_ISDIR(st.st_mode):
        raise UnsafePathError(f"{path} is a folder where the run writes a file")
    os.unlink(path)


def open_new(path: Path, mode: str = "wb", perm: int = 0o644, **kwargs: Any) -> IO[Any]:
    """Open ``path`` for writing as a new file: what was there is removed first (a symbolic
    or hard link included: the file it points to is untouched), then the file is created
    with ``O_CREAT | O_EXCL | O_NOFOLLOW``.

    Parameters
    ----------
    path : Path
        The file.
    mode : str
        ``"wb"``, ``"w"``, ``"ab"``/``"a"`` (append: an existing regular file with one link
        is kept and appended to; anything else is replaced) - as for :func:`open`.
    kwargs
        Passed to :func:`os.fdopen` (``encoding``, ``buffering``, ``newline``).

    Raises
    ------
    UnsafePathError
        A folder is at ``path``.
    OSError
        The file cannot be created (disk full, permission).
    """
    path = Path(path)
    flags = os.O_WRONLY | _NOFOLLOW | _CLOEXEC
    if mode.startswith("a"):
        try:
            fd = os.open(path, flags | os.O_APPEND | _NONBLOCK)
        except FileNotFoundError:
            fd = None
        except OSError:  # a link (ELOOP) or a special file: replaced below
            fd = None
        if fd is not None:
            st = os.fstat(fd)
            if stat.S_ISREG(st.st_mode) and st.st_nlink == 1:
                os.set_blocking(fd, True)
                return os.fdopen(fd, mode, **kwargs)
            os.close(fd)
    _remove(path)
    fd = os.open(path, flags | os.O_CREAT | os.O_EXCL, perm)
    return os.fdopen(fd, mode.replace("a", "w"), **kwargs)


def write_atomic(path: Path, data: bytes | str) -> None:
    """Write ``data`` to ``path`` through a new temporary file (:func:`open_new`) and
    ``os.replace``: a reader sees the old file or the new one, never a part, and a link at
    ``path`` is replaced, not followed."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    raw = data.encode("utf-8") if isinstance(data, str) else data
    try:
        with open_new(tmp, "wb") as fh:
            fh.write(raw)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException as exc:
        try:
            _remove(tmp)
        except OSError:
            pass
        if isinstance(exc, OSError) and not exc.filename:  # disk full: say which file
            raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from None
        raise


def overwrite_in_place(path: Path, data: bytes | str) -> bool:
    """Replace the content of the existing regular file ``path`` by ``data`` in its own
    blocks (write at offset 0, then truncate): the last resort on a full disk, where
    :func:`write_atomic` cannot make its new file. A link, a file of several names or a
    file shorter than ``data`` is left alone.

    Returns
    -------
    bool
        True if the file now holds ``data``.
    """
    raw = data.encode("utf-8") if isinstance(data, str) else data
    try:
        fd = os.open(path, os.O_WRONLY | _NOFOLLOW | _CLOEXEC | _NONBLOCK)
    except OSError:
        return False
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode) or st.st_nlink != 1 or st.st_size < len(raw):
            return False
        os.pwrite(fd, raw, 0)
        os.ftruncate(fd, len(raw))
        os.fsync(fd)
        return True
    except OSError:
        return False
    finally:
        os.close(fd)


def _kind(mode: int) -> str:
    if stat.S_ISFIFO(mode):
        return "a FIFO"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "a special file"


def check_regular(path: Path, what: str | None = None, error: type[Exception] = OrchestratorError) -> int:
    """Refuse an input that is not a regular file (a FIFO would block its reader, ``/dev/zero``
    never ends); return its size in bytes. A symbolic link is followed (the user chose it).

    Raises
    ------
    error
        Missing, unreadable or not a regular file, in one line.
    """
    where = what or str(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise error(f"{where} does not exist") from None
    except OSError as exc:
        raise error(f"{where}: cannot read ({exc.strerror or exc})") from None
    if not stat.S_ISREG(st.st_mode):
        raise error(f"{where}: is {_kind(st.st_mode)}, not a regular file")
    return st.st_size


def read_limited(path: Path, limit: int, what: str | None = None,
                 error: type[Exception] = OrchestratorError, kind: str = "such a file") -> bytes:
    """The bytes of an input file of at most ``limit`` bytes.

    The file is opened without blocking (a FIFO with no writer does not hang), must be a
    regular file (``/dev/zero``, a device, a FIFO or a folder are refused) and is read to
    at most ``limit + 1`` bytes (a file that grows while read is refused too). A symbolic
    link given as input is followed: the user chose it.

    Raises
    ------
    error
        Not a regular file, larger than ``limit`` or unreadable, in one line.
    """
    where = what or str(path)
    try:
        fd = os.open(path, os.O_RDONLY | _NONBLOCK | _CLOEXEC)
    except OSError as exc:
        raise error(f"{where}: cannot read ({exc.strerror or exc})") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise error(f"{where}: is {_kind(st.st_mode)}, not a regular file")
        if st.st_size > limit:
            raise error(f"{where}: {st.st_size} bytes, more than {kind} may hold ({limit})")
        os.set_blocking(fd, True)
        chunks, total = [], 0
        while total <= limit:
            chunk = os.read(fd, min(1 << 20, limit + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
        if total > limit:
            raise error(f"{where}: more than {limit} bytes, more than {kind} may hold")
        return b"".join(chunks)
    except OSError as exc:
        raise error(f"{where}: cannot read ({exc.strerror or exc})") from None
    finally:
        os.close(fd)
