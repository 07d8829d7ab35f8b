"""The recorder alone: rows across blocks and the spill file, flat memory, whole CSV rows
when the disk fills up."""

from __future__ import annotations

import errno
import tracemalloc
from pathlib import Path

import numpy as np
import pytest

from fuzzycosim.orchestrator.observer import Recorder


class FakeExecution:
    """What the recorder reads of an execution: output names, slots and the value vector."""

    def __init__(self, n: int = 3) -> None:
        self.names = [f"c.y[{i + 1}]" for i in range(n)]
        self.values = np.zeros(n)

    def output_names(self) -> list[str]:
        return list(self.names)

    def slot(self, name: str) -> int:
        return self.names.index(name)

    def output_type(self, name: str) -> str:
        return "Real"


def _feed(rec: Recorder, ex: FakeExecution, n: int, h_ns: int = 1_000_000) -> np.ndarray:
    rec.start(ex)
    expected = []
    for k in range(n):
        ex.values[:] = [k, -k, 0.5 * k]
        rec.observe(k * h_ns, k, ex)
        if k % rec.decimation == 0:
            expected.append([k * h_ns / 1e9, k, -k, 0.5 * k])
    rec.finish(ex, None)
    return np.array(expected)


@pytest.mark.parametrize("spill_bytes", [64 << 20, 100_000])
def test_rows_equal_across_blocks_and_spill(tmp_path: Path, spill_bytes: int) -> None:
    rec = Recorder(["c.*"], decimation=3, csv_path=tmp_path / "r.csv", spill_bytes=spill_bytes)
    expected = _feed(rec, FakeExecution(), 30_001)
    assert rec.spilled == (spill_bytes < 64 << 20)
    np.testing.assert_array_equal(rec.data, expected)
    np.testing.assert_array_equal(rec.series("c.y[2]"), expected[:, 2])
    from_csv = np.loadtxt(tmp_path / "r.csv", delimiter=",", skiprows=1)
    np.testing.assert_array_equal(from_csv, expected)  # repr() round-trips doubles exactly


def test_memory_stays_flat_for_a_long_run() -> None:
    """1e6 rows of 4 columns are 32 MB: kept with a 1 MiB spill bound, the recorder's own
    Python-heap peak stays near one block, whatever the run length."""
    rec = Recorder(["c.*"], spill_bytes=1 << 20)
    ex = FakeExecution()
    rec.start(ex)
    tracemalloc.start()
    for k in range(1_000_000):
        rec.observe(k * 1000, k, ex)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    rec.finish(ex, None)
    assert rec.spilled and rec.n_rows == 1_000_000
    assert peak < 4 << 20, f"peak {peak / 2**20:.1f} MiB"
    assert rec.data.shape == (1_000_000, 4)


def test_disk_full_keeps_whole_rows(tmp_path: Path) -> None:
    """A write that fails part-way (ENOSPC after some bytes) is cut back to the last whole row."""
    path = tmp_path / "r.csv"
    rec = Recorder(["c.*"], csv_path=path)
    ex = FakeExecution()
    rec.start(ex)
    real = rec._fh
    budget = [5000]

    class Full:
        def write(self, data: memoryview) -> int:
            if budget[0] <= 0:
                raise OSError(errno.ENOSPC, "No space left on device")
            n = min(len(data), budget[0])
            budget[0] -= n
            return real.write(data[:n])

        def truncate(self, size: int) -> None:
            real.truncate(size)

        def close(self) -> None:
            real.close()

    rec._fh = Full()
    with pytest.raises(OSError, match="No space left"):
        for k in range(10_000):
            ex.values[:] = [k / 3, -k / 7, 1e-300 * k]
            rec.observe(k * 1000, k, ex)
    text = path.read_text()
    assert text.endswith("\n")
    rows = text.splitlines()
    assert len(rows) > 10 and all(r.count(",") == 3 for r in rows)
    np.loadtxt(path, delimiter=",", skiprows=1)  # every number whole
