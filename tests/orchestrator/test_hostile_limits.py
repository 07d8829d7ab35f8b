"""Bounds that hold without an FMU that breaks them: FMI 3.0 array elements, String bytes,
an instance's log, and the file helpers that never follow a planted link (orchestrator/safeio.py)."""

from __future__ import annotations

import errno
import os
import resource
from pathlib import Path
from types import SimpleNamespace

import pytest

from fuzzycosim.orchestrator import fmu as fmu_mod
from fuzzycosim.orchestrator.errors import OrchestratorError, SystemStructureError
from fuzzycosim.orchestrator.fmu import MAX_LOG_LINES, StringTable, fmi3_elements
from fuzzycosim.orchestrator.safeio import (
    UnsafePathError,
    make_folder,
    open_new,
    read_limited,
    write_atomic,
)


def _md(*shapes: tuple[int, ...]) -> SimpleNamespace:
    variables = [SimpleNamespace(causality="output", shape=shape, start=None, name=f"y{i}", type="Float64",
                                 valueReference=i, variability="continuous", initial=None, unit=None,
                                 description=None, declaredType=None) for i, shape in enumerate(shapes)]
    return SimpleNamespace(modelName="Bomb", modelVariables=variables)


@pytest.mark.parametrize("shape", [(10**9,), (10**6, 10**6), (2**40, 2**40, 2**40)])
def test_fmi3_array_bomb_is_refused_before_allocating(shape: tuple[int, ...]) -> None:
    """A declared 1e9-element output (a 7 KB model description) once took all the memory;
    refused now from the shape alone, memory unchanged."""
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    with pytest.raises(SystemStructureError, match="more than the limit of 200,000 .FUZZYCOSIM_MAX_ARRAY_ELEMENTS"):
        fmi3_elements(_md(shape))
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss0 < 20_000  # kB


def test_fmi3_array_limit_counts_the_whole_model_and_is_overridable(monkeypatch: pytest.MonkeyPatch) -> None:
    with pytest.raises(SystemStructureError, match="brings the array elements to 200,001"):
        fmi3_elements(_md((100_000,), (100_001,)))
    monkeypatch.setenv("FUZZYCOSIM_MAX_ARRAY_ELEMENTS", "10")
    assert len(fmi3_elements(_md((2, 5)))) == 10
    with pytest.raises(SystemStructureError, match="limit of 10 "):
        fmi3_elements(_md((11,)))


def test_string_table_is_bounded_by_bytes_as_well_as_count() -> None:
    table = StringTable(limit=100_000, limit_bytes=3 << 20)
    big = "x" * (1 << 20)
    for i in range(3):
        table.index(f"{i}{big}"[: 1 << 20])
    with pytest.raises(SystemStructureError, match="exceed 3 MB"):
        table.index("another" + big)
    assert table.index("0" + big[1:]) == 1  # a value already held costs nothing


class _Target:
    def __init__(self) -> None:
        self.log: list[str] = []
        self.quirks = SimpleNamespace(printf_messages=True)


def test_instance_log_keeps_the_last_lines() -> None:
    """An FMU logging 2 KB at every step grew its instance's log without bound."""
    target = _Target()
    fmu_mod._LIVE["hostile-logger"] = target  # type: ignore[assignment]
    try:
        for i in range(20_000):
            fmu_mod._on_log(None, b"hostile-logger", 0, b"logAll", f"step {i} ".encode() + b"y" * 2000)
        fmu_mod._on_log(None, b"hostile-logger", 0, b"logAll", b"z" * 100_000)
    finally:
        del fmu_mod._LIVE["hostile-logger"]
    assert len(target.log) <= 2 * MAX_LOG_LINES
    assert "step 19999 " in target.log[-2]
    assert target.log[-1].endswith("(100000 characters)") and len(target.log[-1]) < 9000
    assert any("earlier log lines dropped" in line for line in target.log[:1])


def test_logger_proxy_formats_printf_messages_but_never_a_percent_n() -> None:
    """fmpy's proxy formatted ``"%s%s%n"`` sent without arguments (read and write through
    garbage pointers: the process crashed); the project's proxy passes such a message on
    unformatted and formats the others."""
    import ctypes

    from fuzzycosim.orchestrator import _stepper

    proxy = fmu_mod._logger_proxy()
    assert proxy is not None
    lib = ctypes.CDLL(_stepper.__file__)
    assert lib.fcs_format_writes(b"%s%s%n") == 1 and lib.fcs_format_writes(b"%-08.3lln") == 1
    assert lib.fcs_format_writes(b"100%% done: %d of %s") == 0
    target = _Target()
    fmu_mod._LIVE["proxied"] = target  # type: ignore[assignment]
    try:
        proxy(None, b"proxied", 0, b"logAll", b"%s%s%n")
        lib.fcs_logger_proxy(None, b"proxied", 1, b"logAll", b"%d of %s, 100%%", ctypes.c_int(3), b"four")
    finally:
        del fmu_mod._LIVE["proxied"]
    assert target.log == ["[OK] %s%s%n [not formatted: a printf format with %n]", "[WARNING] 3 of four, 100%"]


def test_open_new_replaces_a_planted_link(tmp_path: Path) -> None:
    victim = tmp_path / "victim"
    victim.write_text("keep")
    (tmp_path / "out").mkdir()
    link = tmp_path / "out" / "results.csv"
    link.symlink_to(victim)
    with open_new(link, "w") as fh:
        fh.write("new")
    assert victim.read_text() == "keep" and not link.is_symlink() and link.read_text() == "new"
    hard = tmp_path / "out" / "hard"
    os.link(victim, hard)
    with open_new(hard, "a") as fh:  # a hard link is not appended to: replaced
        fh.write("x")
    assert victim.read_text() == "keep"


def test_write_atomic_replaces_a_link_and_names_the_file_on_disk_full(tmp_path: Path,
                                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    victim = tmp_path / "victim"
    victim.write_text("keep")
    (tmp_path / "run.json").symlink_to(victim)
    write_atomic(tmp_path / "run.json", "{}")
    assert victim.read_text() == "keep" and (tmp_path / "run.json").read_text() == "{}"

    def full(fd: int) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "fsync", full)
    with pytest.raises(OSError) as info:
        write_atomic(tmp_path / "run.json", "{...}")
    assert info.value.errno == errno.ENOSPC and info.value.filename == str(tmp_path / "run.json")
    assert not list(tmp_path.glob(".run.json.*"))


def test_make_folder_refuses_a_link(tmp_path: Path) -> None:
    (tmp_path / "elsewhere").mkdir()
    (tmp_path / "compare").symlink_to(tmp_path / "elsewhere")
    with pytest.raises(UnsafePathError, match="is a symbolic link"):
        make_folder(tmp_path / "compare", "comparison folder")
    (tmp_path / "file").write_text("")
    with pytest.raises(OrchestratorError, match="exists and is not a folder"):
        make_folder(tmp_path / "file")


def test_read_limited_refuses_special_files_without_blocking(tmp_path: Path) -> None:
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    with pytest.raises(OrchestratorError, match="is a FIFO, not a regular file"):
        read_limited(fifo, 100)
    with pytest.raises(OrchestratorError, match="is a device, not a regular file"):
        read_limited(Path("/dev/zero"), 100)
    big = tmp_path / "big"
    big.write_bytes(b"x" * 101)
    with pytest.raises(OrchestratorError, match="101 bytes, more than such a file may hold .100."):
        read_limited(big, 100)
    assert read_limited(big, 101) == b"x" * 101
