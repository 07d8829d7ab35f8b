"""Safe extraction of zip archives (``.ssp`` and ``.fmu``) from untrusted sources.

Every entry must land inside the target folder (no absolute paths, ``..``, drive letters
or symbolic links), and the archive must stay within :class:`ArchiveLimits`: entry count,
total uncompressed size and compression ratio, counted on the bytes actually inflated
(a header that understates an entry's size does not help). Corrupt archives (bad CRC,
unknown compression method, encryption, truncation) and a full disk are one-line
:class:`SystemStructureError` messages; a failed extraction leaves nothing behind.
"""

from __future__ import annotations

import errno
import os
import shutil
import zipfile
import zlib
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

from .errors import SystemStructureError
from .safeio import check_regular

__all__ = ["ArchiveLimits", "env_int", "safe_extract"]

_MiB = 1 << 20


def env_int(name: str, default: int) -> int:
    """A positive whole-number limit from the environment variable ``name``, else ``default``."""
    raw = os.environ.get(name)
    if raw is None or raw == "":
        return default
    try:
        value = int(float(raw))
    except (ValueError, OverflowError):
        raise SystemStructureError(f"environment variable {name}={raw!r} is not a number") from None
    if value <= 0:
        raise SystemStructureError(f"environment variable {name}={raw!r} must be > 0")
    return value


@dataclass(frozen=True)
class ArchiveLimits:
    """Bounds on an archive before and while it is extracted.

    The defaults fit real systems (the largest FMUs of common tools hold tens of MB of
    binaries and tables in a few thousand files) and are overridden by the environment
    variables ``FUZZYCOSIM_MAX_ARCHIVE_BYTES``, ``FUZZYCOSIM_MAX_ARCHIVE_ENTRIES`` and
    ``FUZZYCOSIM_MAX_ARCHIVE_RATIO``.

    Attributes
    ----------
    max_bytes : int
        Total uncompressed size of all entries, bytes (default 2 GiB).
    max_entries : int
        Number of entries (default 20,000).
    max_ratio : int
        Uncompressed / compressed size of the whole archive, checked once more than
        1 MiB has been inflated (default 200; text compresses about 5-20 times).
    max_name : int
        Length of an entry name, characters (default 1024).
    """

    max_bytes: int = 2048 * _MiB
    max_entries: int = 20_000
    max_ratio: int = 200
    max_name: int = 1024

    @classmethod
    def from_environment(cls) -> ArchiveLimits:
        """The defaults, overridden by the ``FUZZYCOSIM_MAX_ARCHIVE_*`` environment variables."""
        d = cls()
        return cls(
            max_bytes=env_int("FUZZYCOSIM_MAX_ARCHIVE_BYTES", d.max_bytes),
            max_entries=env_int("FUZZYCOSIM_MAX_ARCHIVE_ENTRIES", d.max_entries),
            max_ratio=env_int("FUZZYCOSIM_MAX_ARCHIVE_RATIO", d.max_ratio),
        )


def _check_name(archive: Path, name: str, limits: ArchiveLimits, mode: int) -> PurePosixPath:
    if len(name) > limits.max_name:
        raise SystemStructureError(
            f"{archive.name}: archive entry name of {len(name)} characters (limit {limits.max_name})"
        )
    p = PurePosixPath(name.replace("\\", "/"))
    if (
        p.is_absolute()
        or ".." in p.parts
        or (p.parts and ":" in p.parts[0])
        or (mode & 0o170000) == 0o120000
        or "\x00" in name
    ):
        raise SystemStructureError(
            f"{archive.name}: refusing archive entry {name!r} (it would land outside the target folder)"
        )
    if any(len(part.encode("utf-8", "replace")) > 255 for part in p.parts):
        raise SystemStructureError(f"{archive.name}: archive entry {name[:80]!r}...: a name part is too long")
    return p


def _too_large(archive: Path, what: str) -> SystemStructureError:
    return SystemStructureError(
        f"{archive.name}: {what}; refusing to extract (raise FUZZYCOSIM_MAX_ARCHIVE_* if the archive is genuine)"
    )


def safe_extract(archive: Path, target: Path, limits: ArchiveLimits | None = None) -> Path:
    """Extract a zip archive into ``target`` within ``limits``; return ``target`` (resolved).

    Parameters
    ----------
    archive : Path
        The ``.ssp`` or ``.fmu`` file.
    target : Path
        Folder to extract into (created if missing).
    limits : ArchiveLimits, optional
        Default: :meth:`ArchiveLimits.from_environment`.

    Raises
    ------
    SystemStructureError
        Not a zip archive; an entry that would land outside ``target``; more entries,
        bytes or compression than the limits allow; a corrupt entry; no space left.
        What was extracted is removed first.
    """
    limits = limits or ArchiveLimits.from_environment()
    target = Path(target)
    target.mkdir(parents=True, exist_ok=True)
    target = target.resolve()
    check_regular(Path(archive), str(archive), SystemStructureError)
    try:
        zf = zipfile.ZipFile(archive)
    except (zipfile.BadZipFile, zipfile.LargeZipFile, OSError, ValueError, EOFError) as exc:
        raise SystemStructureError(f"{archive}: not a zip archive ({exc})") from None
    compressed = max(1, Path(archive).stat().st_size)
    try:
        with zf:
            infos = zf.infolist()
            if len(infos) > limits.max_entries:
                raise _too_large(archive, f"{len(infos)} entries (limit {limits.max_entries})")
            declared = sum(i.file_size for i in infos)
            if declared > limits.max_bytes:
                raise _too_large(archive, f"{declared} bytes uncompressed (limit {limits.max_bytes})")
            if declared > _MiB and declared > limits.max_ratio * compressed:
                raise _too_large(archive, f"{declared} bytes from {compressed}: compression ratio above "
                                          f"{limits.max_ratio} (a decompression bomb?)")
            plan = []
            for info in infos:
                p = _check_name(archive, info.filename, limits, info.external_attr >> 16)
                dest = (target / p).resolve() if p.parts else target
                if dest != target and target not in dest.parents:
                    raise SystemStructureError(f"{archive.name}: refusing archive entry {info.filename!r}")
                plan.append((info, dest))
            total = 0
            for info, dest in plan:
                if info.is_dir():
                    dest.mkdir(parents=True, exist_ok=True)
                    continue
                dest.parent.mkdir(parents=True, exist_ok=True)
                written = 0
                with zf.open(info) as src, open(dest, "wb") as out:
                    while chunk := src.read(1 << 16):
                        written += len(chunk)
                        total += len(chunk)
                        if written > info.file_size:
                            raise SystemStructureError(
                                f"{archive.name}: entry {info.filename!r} inflates beyond its declared size"
                            )
                        if total > limits.max_bytes:
                            raise _too_large(archive, f"more than {limits.max_bytes} bytes uncompressed")
                        if total > _MiB and total > limits.max_ratio * compressed:
                            raise _too_large(
                                archive, f"compression ratio above {limits.max_ratio} (a decompression bomb?)"
                            )
                        out.write(chunk)
    except SystemStructureError:
        _empty(target)
        raise
    except OSError as exc:
        _empty(target)
        if exc.errno == errno.ENOSPC:
            raise SystemStructureError(f"{archive.name}: no space left on the device while extracting") from None
        raise SystemStructureError(f"{archive.name}: cannot extract ({exc.strerror or exc})") from None
    except (zipfile.BadZipFile, NotImplementedError, RuntimeError, zlib.error, EOFError, ValueError) as exc:
        _empty(target)
        raise SystemStructureError(f"{archive.name}: corrupt archive ({exc})") from None
    return target


def _empty(folder: Path) -> None:
    """Remove what an aborted extraction wrote into ``folder`` (the folder itself stays)."""
    for child in folder.iterdir() if folder.exists() else []:
        if child.is_dir() and not child.is_symlink():
            shutil.rmtree(child, ignore_errors=True)
        else:
            child.unlink(missing_ok=True)
