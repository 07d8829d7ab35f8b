"""Observers: recording to memory and to a streamed CSV file, and a progress bar.

Recording is outside the step loop: the execution calls :meth:`Recorder.observe`
after initialization and after every base step. Rows are written to ``results.csv``
as they are taken and flushed regularly, so a run that fails keeps what it recorded.
"""

from __future__ import annotations

import logging
import re
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from . import scratch
from .errors import SystemStructureError
from .safeio import make_folder, open_new

if TYPE_CHECKING:
    from .views import ExecutionView

__all__ = ["Recorder", "ProgressObserver", "RealTimePacer", "csv_cell", "select_variables"]

logger = logging.getLogger(__name__)


def select_variables(names: list[str], patterns: list[str]) -> list[str]:
    """Names matching any glob pattern, in the order of ``names``.

    Only ``*`` and ``?`` are wildcards; brackets are literal (``controller.u[1]``).

    Raises
    ------
    SystemStructureError
        If a pattern matches nothing.
    """
    chosen: list[str] = []
    for pat in patterns:
        rx = re.compile(
            "".join(".*" if ch == "*" else "." if ch == "?" else re.escape(ch) for ch in pat) + r"\Z"
        )
        hits = [n for n in names if rx.match(n)]
        if not hits:
            raise SystemStructureError(f"record pattern {pat!r} matches no output")
        chosen.extend(h for h in hits if h not in chosen)
    return [n for n in names if n in chosen]


def csv_cell(text: str) -> str:
    """``text`` as one CSV cell (RFC 4180): quoted when it holds a comma, a quote, a line
    break or surrounding spaces, with quotes doubled."""
    if any(ch in text for ch in ',"\r\n') or text != text.strip():
        return '"' + text.replace('"', '""') + '"'
    return text


class Recorder:
    """Record selected outputs every ``decimation`` base steps.

    Memory does not grow with the run length beyond what is recorded: rows are kept in
    blocks of :attr:`block_rows`, and once the kept rows exceed ``spill_bytes`` they move
    to a temporary file that :attr:`data` maps (so a 1e7-step run keeps its resident
    memory flat). Rows streamed to ``results.csv`` are written whole: a row that cannot
    be written completely (disk full) is cut back, so the file always ends with a
    complete row.

    Parameters
    ----------
    patterns : list of str
        Globs over ``instance.variable`` names (``"plant.*"``).
    decimation : int
        Record every ``decimation`` base steps (the initial point is always recorded).
    csv_path : Path, optional
        Stream rows to this CSV file (column ``time``, then one column per variable).
    keep : bool
        Keep the rows (needed for metrics and plots).
    spill_bytes : int
        Kept rows above this size (bytes) go to a temporary file (default 64 MiB).
    """

    block_rows = 4096

    def __init__(
        self,
        patterns: list[str],
        decimation: int = 1,
        csv_path: Path | None = None,
        keep: bool = True,
        spill_bytes: int = 64 << 20,
    ) -> None:
        if decimation < 1:
            raise SystemStructureError(f"record decimation must be >= 1, got {decimation}")
        self.patterns = patterns
        self.decimation = decimation
        self.csv_path = csv_path
        self.keep = keep
        self.spill_bytes = spill_bytes
        self.names: list[str] = []
        self._idx = np.zeros(0, dtype=int)
        self._blocks: list[np.ndarray] = []
        self._fill = 0  # rows used in the last block
        self._n = 0
        self._spill: Path | None = None
        self._spill_fh = None
        self._spilled_rows = 0
        self._view: np.ndarray | None = None
        self._fh = None
        self._csv_size = 0
        self._kinds: list[str] | None = None  # per column: "real", "whole" or "text"; None: all Real
        self._text: Callable[[float], str] | None = None
        self._width = 1

    def start(self, execution: ExecutionView) -> None:
        self.names = select_variables(execution.output_names(), self.patterns)
        self._idx = np.array([execution.slot(n) for n in self.names], dtype=int)
        self._width = 1 + len(self.names)
        types = [execution.output_type(n) for n in self.names]
        # Integer, Enumeration and Boolean columns are written as integers (exact), String
        # columns as (CSV-quoted) text, Real columns in full precision
        kinds = ["text" if t == "String" else "real" if t == "Real" else "whole" for t in types]
        self._kinds = kinds if any(k != "real" for k in kinds) else None
        self._text = execution.text if "text" in kinds else None
        if self.csv_path is not None:
            make_folder(self.csv_path.parent, "output folder")
            self._fh = open_new(self.csv_path, "wb", buffering=0)  # closed in finish(); a planted link is replaced
            self._csv_size = 0
            self._write_line(",".join(csv_cell(n) for n in ["time", *self.names]) + "\n")

    def _write_line(self, line: str) -> None:
        """Write one whole CSV line straight to the file (unbuffered: a row on disk is
        never lost with the process); on failure cut the file back to the end of the
        previous line, so that it never ends mid-number, and re-raise."""
        fh = self._fh
        assert fh is not None
        raw = line.encode("utf-8")
        data = memoryview(raw)
        start = self._csv_size
        try:
            while data:
                n = fh.write(data)
                data = data[n:]
        except OSError:
            self._fh = None
            try:
                fh.truncate(start)
            except OSError:
                pass
            fh.close()
            raise
        self._csv_size = start + len(raw)

    def next_step(self, step_index: int) -> int:
        """The next step recorded after ``step_index`` (see :class:`~.execution.Observer`)."""
        return (step_index // self.decimation + 1) * self.decimation

    def observe(self, t_ns: int, step_index: int, execution: ExecutionView) -> None:
        if step_index % self.decimation:
            return
        t = t_ns / 1e9
        vals = execution.values[self._idx]
        if self.keep:
            if not self._blocks or self._fill == self.block_rows:
                self._new_block()
            row = self._blocks[-1][self._fill]
            row[0] = t
            row[1:] = vals
            self._fill += 1
            self._view = None
        self._n += 1
        if self._fh is not None:
            if self._kinds is None:
                cells = ",".join(map(repr, vals.tolist()))  # Python floats: the shortest round-trip text
            else:
                cells = ",".join(self._cell(v, k) for v, k in zip(vals, self._kinds, strict=True))
            self._write_line(repr(t) + "," + cells + "\n")

    def _cell(self, value: float, kind: str) -> str:
        if kind == "real":
            return repr(float(value))
        if kind == "whole":
            return str(int(value))
        assert self._text is not None
        return csv_cell(self._text(value))

    def _new_block(self) -> None:
        kept = sum(b.nbytes for b in self._blocks)
        if self._blocks and kept >= self.spill_bytes:
            self._spill_blocks()
        self._blocks.append(np.empty((self.block_rows, self._width)))
        self._fill = 0

    def _spill_blocks(self) -> None:
        """Move the kept blocks to the spill file (made on first use)."""
        if self._spill_fh is None:
            self._spill = scratch.make_dir("fcs_rec_") / "rows.f64"
            self._spill_fh = open(self._spill, "wb")  # noqa: SIM115 - open while the rows are mapped
        for b in self._blocks:
            b.tofile(self._spill_fh)
            self._spilled_rows += len(b)
        self._blocks = []

    def finish(self, execution: ExecutionView, error: BaseException | None) -> None:
        if self._fh is not None:
            fh = self._fh
            self._fh = None
            try:
                fh.close()
            except OSError:
                pass

    @property
    def n_rows(self) -> int:
        """Rows recorded so far."""
        return self._n

    @property
    def spilled(self) -> bool:
        """True if the kept rows moved to a temporary file."""
        return self._spill is not None

    @property
    def time(self) -> np.ndarray:
        """Recorded times, s, shape (n,)."""
        return self.data[:, 0]

    @property
    def data(self) -> np.ndarray:
        """Recorded rows, shape (n, 1 + n_variables): time then the variables."""
        if not self.keep:
            raise SystemStructureError("the recorder did not keep data in memory")
        if self._view is None:
            self._view = self._materialize()
        return self._view

    def _materialize(self) -> np.ndarray:
        if not self._blocks and self._spill is None:
            return np.empty((0, self._width))
        if self._spill is None:
            if len(self._blocks) == 1:
                return self._blocks[0][: self._fill]
            return np.concatenate([*self._blocks[:-1], self._blocks[-1][: self._fill]])
        # spilled: everything into the file (the last block as far as filled), mapped read-only
        if self._blocks:
            self._blocks[-1] = self._blocks[-1][: self._fill]
            self._spill_blocks()
        self._fill = 0
        self._spill_fh.flush()
        return np.memmap(self._spill, dtype=np.float64, mode="r", shape=(self._spilled_rows, self._width))

    def series(self, name: str) -> np.ndarray:
        """One recorded variable, shape (n,)."""
        try:
            j = self.names.index(name)
        except ValueError:
            raise SystemStructureError(f"{name!r} was not recorded") from None
        return self._column(j)

    def _column(self, j: int) -> np.ndarray:
        """Column ``j`` of the variables: floats, or the texts (object array) of a String output."""
        col = self.data[:, 1 + j]
        if self._kinds is not None and self._kinds[j] == "text":
            assert self._text is not None
            text = self._text
            return np.array([text(v) for v in col], dtype=object)
        return col

    def as_dict(self) -> dict[str, np.ndarray]:
        """``{"time": ..., name: ...}``, shape (n,) each (a String output's texts as an object array)."""
        d = {"time": self.time}
        for j, n in enumerate(self.names):
            d[n] = self._column(j)
        return d


class ProgressObserver:
    """A tqdm progress bar over base steps (updated every 1 % of the run).

    The bar appears once every component has stepped (one schedule period): the first
    steps of a first run compile the model kernels, and a bar started before them would
    show its rate and remaining time from that compilation. ``before_steps`` is called
    when the run starts stepping (after initialization), e.g. to announce that compilation;
    :attr:`first_period_s` is then the wall time of that first period, s (also handed to
    ``after_first_period``).
    """

    def __init__(self, label: str, enabled: bool = True,
                 before_steps: Callable[[], None] | None = None,
                 after_first_period: Callable[[float], None] | None = None) -> None:
        self.label = label
        self.enabled = enabled
        self.before_steps = before_steps
        self.after_first_period = after_first_period
        self._bar = None
        self._every = 1
        self._last = 0
        self._open_at = 0
        self._total = 0
        self._t0 = 0.0
        self.first_period_s: float | None = None

    def start(self, execution: ExecutionView) -> None:
        if not self.enabled:
            return
        if self.before_steps is not None:
            self.before_steps()
        self._total = execution.n_steps
        self._every = max(1, execution.n_steps // 100)
        self._open_at = min(execution.n_steps, max(1, execution.period))
        self._last = execution.step_index
        self._t0 = time.perf_counter()

    def _open(self, step_index: int) -> None:
        from tqdm import tqdm

        self.first_period_s = time.perf_counter() - self._t0
        if self.after_first_period is not None:
            self.after_first_period(self.first_period_s)

        self._bar = tqdm(total=self._total, initial=step_index, desc=self.label, unit="step",
                         unit_scale=True, leave=False, mininterval=0.2)
        self._last = step_index

    def next_step(self, step_index: int) -> int:
        """The step after ``step_index`` at which the bar moves (see :class:`~.execution.Observer`)."""
        if not self.enabled:
            return 2**62
        if self._bar is None:
            return max(step_index + 1, self._open_at)
        return max(step_index + 1, self._last + self._every)

    def observe(self, t_ns: int, step_index: int, execution: ExecutionView) -> None:
        if not self.enabled:
            return
        if self._bar is None:
            if step_index >= self._open_at and step_index > 0:
                self._open(step_index)
            return
        if step_index - self._last >= self._every:
            self._bar.update(step_index - self._last)
            self._last = step_index

    def finish(self, execution: ExecutionView, error: BaseException | None) -> None:
        if self._bar is not None:
            self._bar.update(execution.step_index - self._last)
            self._bar.close()
            self._bar = None


class RealTimePacer:
    """Sleep so that simulated time advances at ``factor`` x wall-clock time.

    For hardware-in-the-loop-style runs. If the models are slower than the target, the
    run simply goes as fast as it can; :attr:`achieved` reports the factor reached.
    """

    def __init__(self, factor: float) -> None:
        if not (factor > 0):
            raise SystemStructureError(f"real-time factor must be > 0, got {factor!r}")
        self.factor = factor
        self._t0 = 0.0
        self.achieved: float | None = None

    def start(self, execution: ExecutionView) -> None:
        import time

        self._t0 = time.perf_counter()

    def observe(self, t_ns: int, step_index: int, execution: ExecutionView) -> None:
        import time

        target = self._t0 + ((t_ns - execution.start_ns) / 1e9) / self.factor
        delay = target - time.perf_counter()
        if delay > 0:
            time.sleep(delay)

    def finish(self, execution: ExecutionView, error: BaseException | None) -> None:
        import time

        wall = time.perf_counter() - self._t0
        self.achieved = (execution.time - execution.start_time) / wall if wall > 0 else None
