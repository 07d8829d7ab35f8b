"""Safe extraction alone: limits, corrupt entries, nothing left after a refusal."""

from __future__ import annotations

import zipfile
from pathlib import Path

import pytest

from fuzzycosim.orchestrator.archive import ArchiveLimits, safe_extract
from fuzzycosim.orchestrator.errors import SystemStructureError


def _zip(path: Path, entries: dict[str, bytes], method: int = zipfile.ZIP_DEFLATED) -> Path:
    with zipfile.ZipFile(path, "w", method) as zf:
        for name, data in entries.items():
            zf.writestr(name, data)
    return path


def test_extracts_a_normal_archive(tmp_path: Path) -> None:
    a = _zip(tmp_path / "a.zip", {"x/y.txt": b"hello", "z.bin": bytes(range(256)) * 10})
    out = safe_extract(a, tmp_path / "out")
    assert (out / "x" / "y.txt").read_bytes() == b"hello"
    assert (out / "z.bin").stat().st_size == 2560


@pytest.mark.parametrize("limits, entries, message", [
    (ArchiveLimits(max_entries=3), {f"e{i}": b"" for i in range(4)}, "4 entries .limit 3."),
    (ArchiveLimits(max_bytes=1000), {"a": b"x" * 600, "b": b"y" * 600}, "1200 bytes uncompressed .limit 1000."),
    (ArchiveLimits(max_ratio=10), {"zeros": bytes(4 << 20)}, "compression ratio above 10"),
    (ArchiveLimits(max_name=20), {"n" * 21: b""}, "name of 21 characters .limit 20."),
])
def test_limits(tmp_path: Path, limits: ArchiveLimits, entries: dict[str, bytes], message: str) -> None:
    a = _zip(tmp_path / "a.zip", entries)
    with pytest.raises(SystemStructureError, match=message):
        safe_extract(a, tmp_path / "out", limits)
    assert list((tmp_path / "out").iterdir()) == []


def test_limits_from_the_environment(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("FUZZYCOSIM_MAX_ARCHIVE_ENTRIES", "2")
    a = _zip(tmp_path / "a.zip", {"a": b"", "b": b"", "c": b""})
    with pytest.raises(SystemStructureError, match="3 entries .limit 2."):
        safe_extract(a, tmp_path / "out")
    monkeypatch.setenv("FUZZYCOSIM_MAX_ARCHIVE_ENTRIES", "many")
    with pytest.raises(SystemStructureError, match="FUZZYCOSIM_MAX_ARCHIVE_ENTRIES='many' is not a number"):
        safe_extract(a, tmp_path / "out")


def test_bad_crc_removes_what_was_extracted(tmp_path: Path) -> None:
    a = _zip(tmp_path / "a.zip", {"first.txt": b"fine", "second.txt": b"the content of the second entry"},
             zipfile.ZIP_STORED)
    data = bytearray(a.read_bytes())
    i = data.find(b"the content")
    data[i] ^= 1
    a.write_bytes(bytes(data))
    with pytest.raises(SystemStructureError, match="corrupt archive"):
        safe_extract(a, tmp_path / "out")
    assert list((tmp_path / "out").iterdir()) == []


def test_entry_inflating_beyond_its_declared_size(tmp_path: Path) -> None:
    """A header that understates an entry's size does not get it past the limits."""
    a = _zip(tmp_path / "a.zip", {"big": b"z" * 100_000})
    data = bytearray(a.read_bytes())
    for sig, off in ((b"PK\x03\x04", 22), (b"PK\x01\x02", 24)):  # uncompressed size fields
        i = data.find(sig)
        data[i + off:i + off + 4] = (100).to_bytes(4, "little")
    a.write_bytes(bytes(data))
    with pytest.raises(SystemStructureError, match="beyond its declared size|corrupt archive"):
        safe_extract(a, tmp_path / "out")
