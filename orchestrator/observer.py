"""Observers: recording to memory and to a streamed CSV file, and a progress bar.

Recording is outside the step loop: the execution calls :meth:`Recorder.observe`
after initialization and after every base step. Rows are written to ``results.csv``
as they are taken and flushed regularly, so a run that fails keeps what it recorded.
"""

from __future__ import annotations

import logging
import re
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .errors import SystemStructureError

if TYPE_CHECKING:
    from .execution import Execution

__all__ = ["Recorder", "ProgressObserver", "RealTimePacer", "select_variables"]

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


class Recorder:
    """Record selected outputs every ``decimation`` base steps.

    Parameters
    ----------
    patterns : list of str
        Globs over ``instance.variable`` names (``"plant.*"``).
    decimation : int
        Record every ``decimation`` base steps (the initial point is always recorded).
    csv_path : Path, optional
        Stream rows to this CSV file (column ``time``, then one column per variable).
    keep : bool
        Keep the rows in memory (needed for metrics and plots).
    """

    def __init__(
        self,
        patterns: list[str],
        decimation: int = 1,
        csv_path: Path | None = None,
        keep: bool = True,
        flush_every: int = 2000,
    ) -> None:
        if decimation < 1:
            raise SystemStructureError(f"record decimation must be >= 1, got {decimation}")
        self.patterns = patterns
        self.decimation = decimation
        self.csv_path = csv_path
        self.keep = keep
        self.flush_every = flush_every
        self.names: list[str] = []
        self._idx = np.zeros(0, dtype=int)
        self._rows: np.ndarray | None = None
        self._n = 0
        self._fh = None
        self._pending = 0

    def start(self, execution: Execution) -> None:
        self.names = select_variables(execution.output_names(), self.patterns)
        self._idx = np.array([execution.slot(n) for n in self.names], dtype=int)
        capacity = execution.n_steps // self.decimation + 2
        if self.keep:
            self._rows = np.full((capacity, 1 + len(self.names)), np.nan)
        if self.csv_path is not None:
            self.csv_path.parent.mkdir(parents=True, exist_ok=True)
            # line-buffered: every row reaches the file when it is taken, so even a crash of
            # the process loses nothing already stepped
            self._fh = open(self.csv_path, "w", encoding="utf-8", newline="\n", buffering=1)  # noqa: SIM115
            self._fh.write(",".join(["time", *self.names]) + "\n")

    def observe(self, t_ns: int, step_index: int, execution: Execution) -> None:
        if step_index % self.decimation:
            return
        t = t_ns / 1e9
        vals = execution.values[self._idx]
        if self._rows is not None:
            self._rows[self._n, 0] = t
            self._rows[self._n, 1:] = vals
        self._n += 1
        if self._fh is not None:
            self._fh.write(repr(t) + "," + ",".join(repr(float(v)) for v in vals) + "\n")
            self._pending += 1
            if self._pending >= self.flush_every:
                self._fh.flush()
                self._pending = 0

    def finish(self, execution: Execution, error: BaseException | None) -> None:
        if self._fh is not None:
            self._fh.flush()
            self._fh.close()
            self._fh = None

    @property
    def time(self) -> np.ndarray:
        """Recorded times, s, shape (n,)."""
        return self.data[:, 0]

    @property
    def data(self) -> np.ndarray:
        """Recorded rows, shape (n, 1 + n_variables): time then the variables."""
        if self._rows is None:
            raise SystemStructureError("the recorder did not keep data in memory")
        return self._rows[: self._n]

    def series(self, name: str) -> np.ndarray:
        """One recorded variable, shape (n,)."""
        try:
            j = self.names.index(name)
        except ValueError:
            raise SystemStructureError(f"{name!r} was not recorded") from None
        return self.data[:, 1 + j]

    def as_dict(self) -> dict[str, np.ndarray]:
        """``{"time": ..., name: ...}``."""
        d = {"time": self.time}
        for j, n in enumerate(self.names):
            d[n] = self.data[:, 1 + j]
        return d


class ProgressObserver:
    """A tqdm progress bar over base steps (updated every 1 % of the run)."""

    def __init__(self, label: str, enabled: bool = True) -> None:
        self.label = label
        self.enabled = enabled
        self._bar = None
        self._every = 1
        self._last = 0

    def start(self, execution: Execution) -> None:
        if not self.enabled:
            return
        from tqdm import tqdm

        self._bar = tqdm(total=execution.n_steps, desc=self.label, unit="step",
                         unit_scale=True, leave=False, mininterval=0.2)
        self._every = max(1, execution.n_steps // 100)

    def observe(self, t_ns: int, step_index: int, execution: Execution) -> None:
        if self._bar is not None and (step_index - self._last >= self._every):
            self._bar.update(step_index - self._last)
            self._last = step_index

    def finish(self, execution: Execution, error: BaseException | None) -> None:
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

    def start(self, execution: Execution) -> None:
        import time

        self._t0 = time.perf_counter()

    def observe(self, t_ns: int, step_index: int, execution: Execution) -> None:
        import time

        target = self._t0 + (t_ns / 1e9) / self.factor
        delay = target - time.perf_counter()
        if delay > 0:
            time.sleep(delay)

    def finish(self, execution: Execution, error: BaseException | None) -> None:
        import time

        wall = time.perf_counter() - self._t0
        self.achieved = execution.time / wall if wall > 0 else None
