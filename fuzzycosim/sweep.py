"""Parameter sweeps and Monte-Carlo studies on Dask distributed.

A sweep is a list of runs: every system of the specification, at every point of the
parameter sample (a grid, uniform random draws, or a Latin hypercube), for every seed.
One run is one whole co-simulation (:func:`fuzzycosim.app.run_system`) executed in a
Dask worker *process*: pythonfmu FMUs share one interpreter per process, so threads
would serialize on it (runs inside one worker process are serialized by a lock, so a
worker started with several threads stays correct, merely not faster).

Without a scheduler address :func:`run_sweep` starts a ``LocalCluster`` of worker
processes (one per core, one thread each) and closes it at the end; with one it
submits to that cluster. The specification, and therefore the result table, is the
same either way. Workers need no checkout, build folder or shared file system: the
driver builds and designs once and ships each system with its FMUs to the workers
(:mod:`fuzzycosim.cluster`: content-addressed, each FMU received once per worker);
they need only fuzzycosim installed, of the driver's version.

A sweep is counted before it is expanded: more than ``max_runs`` runs (default
:data:`MAX_RUNS`, ``--max-runs``) is an error, so a mistyped grid never fills memory.

Results travel back to the driver: every finished run is appended at once to
``rows.jsonl`` in the output folder (nothing finished is lost on an interrupt or a
crash of the driver); at the end ``results.parquet`` (pyarrow), ``results.csv``,
``sweep.json`` (specification, versions, cluster, wall time) and ``summary.png`` are
written; with
``trajectories`` each run's ``results.csv`` and ``run.json`` come back with its row and
are written under ``runs/`` there. ``resume=True`` finishes the runs of the same sweep
that are missing from ``rows.jsonl``; the same sweep means the same specification and
the same inputs (system files, the files they extend, designed gains, FMU build
hashes): after any of them changed, resuming is refused.

A run that fails is a row with ``status = "failed"`` and its message. A worker that
dies is handled by Dask: its tasks are rescheduled on the other workers (a task whose
workers die three times is recorded as failed with the reason); rows are keyed by the
run index, so each run appears exactly once.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import logging
import math
import os
import re
import shutil
import signal
import socket
import tempfile
import threading
import time
import zlib
from collections.abc import Callable, Iterable, Mapping
from concurrent.futures import CancelledError
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from fuzzycosim.app import RunInterrupted
from fuzzycosim.cluster import (
    SystemBundle,
    bundle_system,
    cache_root,
    check_versions,
    describe_change,
    input_hashes,
    installed_version,
    materialize,
)
from fuzzycosim.orchestrator import scratch
from fuzzycosim.orchestrator.errors import ConfigurationError, OrchestratorError, SystemStructureError
from fuzzycosim.orchestrator.fmu import load_image
from fuzzycosim.orchestrator.loader import load_system
from fuzzycosim.orchestrator.structure import (
    MetricSpec,
    SystemStructure,
    check_keys,
    evaluate_number,
    load_yaml,
    parse_metrics,
    split_variable,
    whole_number,
)
from fuzzycosim.runfolder import (
    RunFolder,
    UnsafePathError,
    make_folder,
    open_new,
    read_limited,
    write_json_atomic,
)

__all__ = [
    "MAX_RUNS",
    "ParamRange",
    "SweepError",
    "SweepInterrupted",
    "SweepSpec",
    "check_size",
    "count_runs",
    "expand_runs",
    "execute_run",
    "load_sweep_spec",
    "parse_range",
    "parse_seeds",
    "plot_sweep",
    "read_table",
    "run_shipped",
    "run_sweep",
]

logger = logging.getLogger(__name__)

ROOT = Path(__file__).resolve().parent.parent
SAMPLES = ("grid", "random", "lhs")
#: columns that vary between identical sweeps (timings, placement)
VOLATILE_COLUMNS = ("wall_time_s", "worker", "worker_peak_rss_mb")
#: default largest number of runs a sweep may have (``max_runs``, ``--max-runs``)
MAX_RUNS = 100_000
#: files of a run that come back to the driver with ``trajectories``
TRAJECTORY_FILES = ("results.csv", "run.json")


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


def _lost_text(scheduler: str | None, exc: BaseException) -> str:
    where = f"the Dask scheduler at {scheduler}" if scheduler else "the local Dask cluster"
    return f"{where} was lost ({type(exc).__name__})"


def _quietly(call: Callable[..., Any], *args: Any, **kwargs: Any) -> None:
    """Call a Dask clean-up that may fail once the cluster is gone; a failure is logged (debug)."""
    kwargs = {k: v for k, v in kwargs.items() if v is not None}
    try:
        call(*args, **kwargs)
    except Exception as exc:  # noqa: BLE001 - clean-up of a cluster that may be gone
        logger.debug("sweep: %s: %s", getattr(call, "__name__", call), exc)


class SweepError(OrchestratorError):
    """A sweep specification is invalid, or the sweep cannot be carried out."""


class SweepInterrupted(SweepError, RunInterrupted):  # noqa: N818 - an outcome, not an error
    """A sweep ended by Ctrl-C or a signal; the finished rows are kept (``--resume`` finishes);
    the command line exits with 130 (143 after ``SIGTERM``) as for an interrupted run."""


# ---------------------------------------------------------------------- specification
@dataclass(frozen=True)
class ParamRange:
    """One swept parameter: ``key = INSTANCE.VARIABLE`` in ``[low, high]``.

    With ``relative`` true the bounds are fractions of the nominal value
    (``-15%:15%`` gives ``low = -0.15``, ``high = 0.15``: nominal x (1 + bound)).
    ``n`` is the number of grid points (``--sample grid`` only).
    """

    key: str
    low: float
    high: float
    n: int | None = None
    relative: bool = False

    def bounds(self, nominal: float | None) -> tuple[float, float]:
        """Absolute bounds, given the parameter's nominal value."""
        if not self.relative:
            return self.low, self.high
        if nominal is None or not math.isfinite(nominal):
            raise SweepError(f"--param {self.key}: relative bounds need a nominal value, the parameter has none")
        lo, hi = nominal * (1 + self.low), nominal * (1 + self.high)
        return (min(lo, hi), max(lo, hi))

    def text(self) -> str:
        """The range as written on the command line."""
        if self.relative:
            core = f"{self.low * 100:g}%:{self.high * 100:g}%"
        else:
            core = f"{self.low!r}:{self.high!r}"
        return f"{self.key}={core}" + (f":{self.n}" if self.n is not None else "")


def parse_range(text: str) -> ParamRange:
    """``INSTANCE.VARIABLE=LOW:HIGH[:N]``; ``LOW`` and ``HIGH`` may be percentages
    of the nominal value (``plant.p1=-15%:15%``) or number expressions (``pi/2``).

    Raises
    ------
    SweepError
        Malformed text, ``LOW > HIGH``, ``N < 1``.
    """
    key, eq, rng = text.partition("=")
    key = key.strip()
    if not eq or "." not in key:
        raise SweepError(f"--param {text!r}: expected INSTANCE.VARIABLE=LOW:HIGH[:N]")
    try:
        split_variable(key, f"--param {text!r}")
    except OrchestratorError as exc:
        raise SweepError(str(exc)) from None
    parts = [p.strip() for p in rng.split(":")]
    if len(parts) not in (2, 3) or not all(parts):
        raise SweepError(f"--param {text!r}: expected LOW:HIGH or LOW:HIGH:N after '='")
    pct = [p.endswith("%") for p in parts[:2]]
    if pct[0] != pct[1]:
        raise SweepError(f"--param {text!r}: give both bounds as percentages or neither")
    try:
        lo, hi = (evaluate_number(p.rstrip("%"), f"--param {key}") for p in parts[:2])
    except OrchestratorError as exc:
        raise SweepError(str(exc)) from None
    if pct[0]:
        lo, hi = lo / 100.0, hi / 100.0
    if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi:
        raise SweepError(f"--param {text!r}: need finite LOW <= HIGH")
    n = None
    if len(parts) == 3:
        if not re.fullmatch(r"\d+", parts[2]) or int(parts[2]) < 1:
            raise SweepError(f"--param {text!r}: N must be a positive integer")
        n = int(parts[2])
    return ParamRange(key, float(lo), float(hi), n, pct[0])


def parse_seeds(text: str | Iterable[int] | None, max_count: int = MAX_RUNS) -> tuple[int, ...]:
    """``A..B`` (inclusive), ``A,B,C`` or ``A``; an iterable of integers passes through.

    A range of more than ``max_count`` seeds is refused before it is built (a sweep
    cannot have more runs than seeds, see :data:`MAX_RUNS`).
    """
    if text is None:
        return ()
    if not isinstance(text, str):
        seeds = tuple(int(s) for s in text)
    else:
        m = re.fullmatch(r"\s*(\d+)\s*\.\.\s*(\d+)\s*", text)
        if m:
            a, b = int(m.group(1)), int(m.group(2))
            if a > b:
                raise SweepError(f"--seeds {text!r}: A must not exceed B")
            if b - a + 1 > max_count:
                raise SweepError(f"--seeds {text!r}: {b - a + 1:,} seeds, more runs than the limit of "
                                 f"{max_count:,} (--max-runs)")
            seeds = tuple(range(a, b + 1))
        elif re.fullmatch(r"\s*\d+(\s*,\s*\d+)*\s*", text):
            seeds = tuple(int(s) for s in text.split(","))
        else:
            raise SweepError(f"--seeds {text!r}: expected A..B, A,B,C or A (non-negative integers)")
    if len(set(seeds)) != len(seeds):
        raise SweepError("--seeds: a seed is repeated")
    return seeds


@dataclass(frozen=True)
class SweepSpec:
    """Everything that determines a sweep's result table.

    Attributes
    ----------
    systems : tuple of str
        Scenario names or YAML paths; every system gets the same parameter points.
    params : tuple of ParamRange
    seeds : tuple of int
        Replications; each seed is written to every ``seed_params`` parameter.
    seed_params : tuple of str
        Default: every parameter named ``seed`` of the systems' components.
    sample : {"grid", "random", "lhs"}
    samples : int or None
        Number of points for ``random`` and ``lhs`` (grid: product of the ``n``).
    sample_seed : int
        Seed of the random and Latin-hypercube samplers.
    stop : float or None
        Stop time, s (default: each system's).
    sets : dict
        Fixed parameter overrides applied to every run.
    metrics : tuple of MetricSpec
        Metrics added to (or replacing) the systems' declared ones.
    trajectories : bool
        Keep every run's ``results.csv`` under ``OUT/runs/``.
    record_decimation : int or None
        Recording decimation of the runs (default: each system's).
    plot_metrics : tuple of str
        Metrics of the summary plot (default: the first four).
    """

    systems: tuple[str, ...]
    params: tuple[ParamRange, ...] = ()
    seeds: tuple[int, ...] = ()
    seed_params: tuple[str, ...] = ()
    sample: str = "grid"
    samples: int | None = None
    sample_seed: int = 0
    stop: float | None = None
    sets: Mapping[str, float] = field(default_factory=dict)
    metrics: tuple[MetricSpec, ...] = ()
    trajectories: bool = False
    record_decimation: int | None = None
    plot_metrics: tuple[str, ...] = ()

    def validate(self) -> None:
        """Raise SweepError on an inconsistent specification."""
        if not self.systems:
            raise SweepError("a sweep needs at least one system")
        if self.sample not in SAMPLES:
            raise SweepError(f"--sample {self.sample!r}: choose one of {', '.join(SAMPLES)}")
        keys = [p.key for p in self.params]
        if len(set(keys)) != len(keys):
            raise SweepError("a parameter is swept twice")
        if self.sample == "grid":
            missing = [p.key for p in self.params if p.n is None]
            if missing:
                raise SweepError(f"--sample grid needs LOW:HIGH:N; no N for {', '.join(missing)}")
            if self.samples is not None:
                raise SweepError("--samples applies to --sample random and lhs; a grid has N per parameter")
        else:
            if not self.params:
                raise SweepError(f"--sample {self.sample} needs at least one --param")
            if self.samples is None or self.samples < 1:
                raise SweepError(f"--sample {self.sample} needs --samples N (N >= 1)")
        if self.stop is not None and not (math.isfinite(self.stop) and self.stop > 0):
            raise SweepError(f"--stop {self.stop}: must be positive")
        if self.record_decimation is not None and self.record_decimation < 1:
            raise SweepError("--decimate must be >= 1")
        for key, value in self.sets.items():  # refused here, not in every worker
            if not isinstance(value, (int, float)) or math.isnan(value):
                raise SweepError(f"set {key}: value {value!r} is not a number")
        overlap = set(keys) & set(self.sets) | set(self.seed_params) & (set(keys) | set(self.sets))
        if overlap:
            raise SweepError(f"{', '.join(sorted(overlap))}: both swept/seeded and fixed")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (``sweep.json``, the resume check)."""
        return {
            "systems": list(self.systems),
            "params": [asdict(p) for p in self.params],
            "seeds": list(self.seeds),
            "seed_params": list(self.seed_params),
            "sample": self.sample,
            "samples": self.samples,
            "sample_seed": self.sample_seed,
            "stop": self.stop,
            "sets": dict(sorted(self.sets.items())),
            "metrics": [asdict(m) for m in self.metrics],
            "trajectories": self.trajectories,
            "record_decimation": self.record_decimation,
            "plot_metrics": list(self.plot_metrics),
        }

    def digest(self) -> str:
        """Short hash of the specification alone (the digest of a sweep, its task keys and
        resume check, also covers its inputs: see :func:`run_sweep`)."""
        return hashlib.sha256(json.dumps(self.to_dict(), sort_keys=True).encode()).hexdigest()[:12]


def _names(raw: Any, where: str) -> tuple[str, ...]:
    """A list of names in a specification, or one name."""
    if isinstance(raw, str):
        return (raw,)
    if raw is None:
        return ()
    if not isinstance(raw, (list, tuple)) or not all(isinstance(x, (str, int, float)) for x in raw):
        raise SweepError(f"{where}: expected a list of names, got {type(raw).__name__}")
    return tuple(str(x) for x in raw)


def load_sweep_spec(path: Path, max_runs: int = MAX_RUNS) -> dict[str, Any]:
    """Read a sweep specification file (YAML) into keyword arguments of :class:`SweepSpec`.

    Keys: ``systems``, ``params`` (mapping of key to ``LOW:HIGH[:N]``), ``seeds``
    (``A..B``), ``seed_params``, ``sample``, ``samples``, ``sample_seed``, ``stop``,
    ``sets``, ``metrics`` (as in a scenario), ``trajectories``, ``record_decimation``,
    ``plot_metrics``.
    """
    where = f"sweep specification {path}"
    data = load_yaml(Path(path), where, error=SweepError)
    if not isinstance(data, Mapping):
        raise SweepError(f"{where}: must hold a mapping")
    check_keys(data, ("systems", "params", "seeds", "seed_params", "sample", "samples", "sample_seed", "stop",
                      "sets", "metrics", "trajectories", "record_decimation", "plot_metrics", "description"),
               where, error=SweepError)
    out: dict[str, Any] = {}
    for key in ("systems", "seed_params", "plot_metrics"):
        if key in data:  # a list of names, or one name (not iterated by character)
            out[key] = _names(data[key], f"{where}: {key}")
    for key in ("params", "sets"):
        if data.get(key) is not None and not isinstance(data[key], Mapping):
            raise SweepError(f"{where}: '{key}' must be a mapping of INSTANCE.VARIABLE to "
                             f"{'LOW:HIGH[:N]' if key == 'params' else 'a value'}, got {type(data[key]).__name__}")
    if "params" in data:
        out["params"] = tuple(parse_range(f"{k}={v}") for k, v in (data["params"] or {}).items())
    if data.get("seeds") is not None:
        out["seeds"] = parse_seeds(str(data["seeds"]), max_runs)
    for key in ("sample",):
        if key in data:
            out[key] = str(data[key])
    for key, low, high in (("samples", 1, max(1, max_runs)), ("sample_seed", 0, 2**32 - 1),
                           ("record_decimation", 1, 2**31 - 1)):
        if data.get(key) is not None:
            try:
                out[key] = whole_number(data[key], f"{where}: {key}", low, high)
            except SystemStructureError as exc:
                raise SweepError(str(exc)) from None
    if data.get("stop") is not None:
        out["stop"] = evaluate_number(data["stop"], f"{where}: stop")
    if data.get("sets"):
        out["sets"] = {str(k): evaluate_number(v, f"{where}: sets {k}") for k, v in data["sets"].items()}
    if data.get("metrics"):
        out["metrics"] = tuple(parse_metrics(data["metrics"], where))
    if "trajectories" in data:
        out["trajectories"] = bool(data["trajectories"])
    return out


# ---------------------------------------------------------------------- expansion
def _model_parameters(fmu_path: Path) -> dict[str, float | None]:
    from fmpy import read_model_description

    from fuzzycosim.orchestrator.fmu import fmi3_elements

    md = read_model_description(str(fmu_path), validate=False)
    scalars = fmi3_elements(md) if md.fmiVersion == "3.0" else {v.name: v for v in md.modelVariables}
    out: dict[str, float | None] = {}
    for name, v in scalars.items():
        if v.causality == "parameter":
            try:
                out[name] = float(v.start) if v.start is not None else None
            except (TypeError, ValueError):
                out[name] = None
    return out


def system_parameters(system_name: str, fmu_dir: Path) -> dict[str, float | None]:
    """Every parameter of a system as ``instance.variable``: the value the system
    gives it (its YAML), else the FMU's start value."""
    system = load_system(system_name)
    out: dict[str, float | None] = {}
    for cname, comp in system.components.items():
        path = fmu_dir / f"{comp.fmu}.fmu"
        if not path.exists():
            raise SweepError(f"system {system.name}: {path} is not built")
        for var, start in _model_parameters(path).items():
            out[f"{cname}.{var}"] = comp.parameters.get(var, start)
    return out


def _unit_points(spec: SweepSpec) -> np.ndarray:
    """Sample points in the unit cube, shape (n_points, n_params)."""
    d = len(spec.params)
    if d == 0:
        return np.zeros((1, 0))
    if spec.sample == "grid":
        axes = [np.linspace(0.0, 1.0, p.n) if p.n > 1 else np.array([0.5]) for p in spec.params]
        return np.array(list(itertools.product(*axes)), dtype=float)
    if spec.sample == "random":
        return np.random.default_rng(spec.sample_seed).random((spec.samples, d))
    from scipy.stats import qmc

    return qmc.LatinHypercube(d=d, seed=spec.sample_seed).random(spec.samples)


def count_runs(spec: SweepSpec) -> int:
    """The number of runs of a (valid) sweep, counted without building any: systems x
    points x seeds (an exact integer, however large)."""
    if not spec.params:
        points = 1
    elif spec.sample == "grid":
        points = math.prod(int(p.n or 1) for p in spec.params)
    else:
        points = int(spec.samples or 0)
    return len(spec.systems) * points * max(1, len(spec.seeds))


def check_size(spec: SweepSpec, max_runs: int = MAX_RUNS) -> int:
    """Validate ``spec`` and count its runs; return the count.

    Raises
    ------
    SweepError
        Invalid specification, or more than ``max_runs`` runs (one line with the count
        and how it arises).
    """
    spec.validate()
    n = count_runs(spec)
    if n > max_runs:
        if spec.params and spec.sample == "grid":
            how = " x ".join(str(p.n) for p in spec.params) + " grid points"
        elif spec.params:
            how = f"{spec.samples:,} samples"
        else:
            how = "1 point"
        how = f"{len(spec.systems)} system(s) x {how}" + (f" x {len(spec.seeds):,} seeds" if spec.seeds else "")
        raise SweepError(f"the sweep has {n:,} runs ({how}), more than the limit of {max_runs:,}; "
                         "sweep fewer points or raise --max-runs")
    return n


def expand_runs(spec: SweepSpec, fmu_dir: Path, max_runs: int = MAX_RUNS) -> list[dict[str, Any]]:
    """The sweep's runs in their fixed order (system, point, seed).

    Each run: ``run`` (index), ``system``, ``point``, ``seed`` (or None), ``params``
    (``{key: value}`` of the swept parameters) and ``sets`` (every override: fixed,
    swept and seed). The runs are counted first (:func:`check_size`): none is built
    when there are more than ``max_runs``.

    Raises
    ------
    SweepError
        More than ``max_runs`` runs; a swept, fixed or seed parameter that no component
        of a system has; a seeded sweep of a system without seed parameter.
    """
    check_size(spec, max_runs)
    unit = _unit_points(spec)
    runs: list[dict[str, Any]] = []
    for system in spec.systems:
        params = system_parameters(system, fmu_dir)
        name = load_system(system).name

        def check(key: str, what: str, params: dict[str, float | None] = params, name: str = name) -> None:
            if key not in params:
                close = [k for k in params if k.split(".", 1)[0] == key.split(".", 1)[0]][:12]
                raise SweepError(f"{what} {key}: system {name} has no such parameter"
                                 + (f" (its {key.split('.', 1)[0]} has: {', '.join(close)})" if close else ""))

        for p in spec.params:
            check(p.key, "--param")
        for k in spec.sets:
            check(k, "--set")
        seed_params = spec.seed_params or tuple(k for k in params if k.split(".", 1)[1] == "seed")
        for k in seed_params:
            check(k, "--seed-param")
        if spec.seeds and not seed_params:
            raise SweepError(f"--seeds: system {name} has no parameter named seed; name one with --seed-param")
        bounds = [p.bounds(params[p.key]) for p in spec.params]
        for point, u in enumerate(unit):
            values = {p.key: float(lo + (hi - lo) * ui) for p, (lo, hi), ui in zip(spec.params, bounds, u, strict=True)}
            for seed in spec.seeds or (None,):
                sets = dict(spec.sets)
                sets.update(values)
                if seed is not None:
                    sets.update({k: float(seed) for k in seed_params})
                runs.append({"run": len(runs), "system": system, "system_name": name, "point": point,
                             "seed": seed, "params": values, "sets": sets})
    return runs


# ---------------------------------------------------------------------- worker side
_RUN_LOCK = threading.Lock()
def _peak_rss_mb() -> float:
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _row_head(task: Mapping[str, Any]) -> dict[str, Any]:
    """The columns of a run's row that its specification fixes: index, system, point,
    seed and the swept parameters."""
    return {"run": task["run"], "system": task["system_name"], "point": task["point"], "seed": task["seed"],
            **task["params"]}


def _failed_row(task: Mapping[str, Any], error: str, worker: str | None = None) -> dict[str, Any]:
    """The row of a run that never ran (it failed before or outside the co-simulation)."""
    return {**_row_head(task), "status": "failed", "error": error, "wall_time_s": None, "worker": worker,
            "worker_peak_rss_mb": None}


def _worker_name() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def execute_run(task: Mapping[str, Any], system: SystemStructure | None = None,
                files: dict[str, bytes] | None = None, tmp_root: Path | None = None) -> dict[str, Any]:
    """Run one co-simulation of a sweep (in a worker process); return its table row.

    Never raises for a failing run: the row then has ``status = "failed"`` and
    ``error``. The row holds ``run``, ``system``, ``point``, ``seed``, the swept
    parameters, every metric value, ``status``, ``error``, ``wall_time_s``, ``worker``
    (host:pid) and ``worker_peak_rss_mb``.

    Parameters
    ----------
    task
        One run of :func:`expand_runs` with ``stop``, ``metrics``, ``record_decimation``
        and ``build_dir``; with ``trajectory_dir`` the run's files are kept there.
    system
        The system to run (a shipped one, :func:`run_shipped`); default: ``task["system"]``
        loaded by name, its FMUs from ``task["build_dir"]``.
    files
        When given, the run's :data:`TRAJECTORY_FILES` are put into it (zlib-compressed)
        before its temporary folder is removed.
    tmp_root
        Where the run's temporary folder is made (default: the system's temporary folder).
    """
    from fuzzycosim.app import run_system

    with _RUN_LOCK:
        row = _row_head(task)
        keep = task.get("trajectory_dir")
        if tmp_root is not None:
            Path(tmp_root).mkdir(parents=True, exist_ok=True)
        run_dir = Path(keep) if keep else Path(tempfile.mkdtemp(prefix="fcs-sweep-", dir=tmp_root))
        t0 = time.perf_counter()
        status, error, metrics = "ok", None, {}
        try:
            metric_specs = [MetricSpec(**m) for m in task.get("metrics", ())]
            info = run_system(system if system is not None else task["system"], out_dir=run_dir,
                              stop=task.get("stop"), progress=False, sets=dict(task["sets"]),
                              build_dir=Path(task["build_dir"]), record_decimation=task.get("record_decimation"),
                              metrics=metric_specs, build=False)
            metrics = {k: m["value"] for k, m in info["metrics"].items()}
        except (OrchestratorError, ConfigurationError) as exc:
            status, error = "failed", str(exc) or type(exc).__name__
        except Exception as exc:  # a defect must not end the sweep: record it with its type
            logger.exception("run %s raised", task["run"])
            status, error = "failed", f"{type(exc).__name__}: {exc}"
        finally:
            if files is not None:
                for name in TRAJECTORY_FILES:
                    try:
                        files[name] = zlib.compress((run_dir / name).read_bytes(), 3)
                    except OSError:  # a run that failed before writing it
                        pass
            if not keep:
                shutil.rmtree(run_dir, ignore_errors=True)
        row.update({k: (None if v is None else float(v)) for k, v in metrics.items()})
        row.update({"status": status, "error": error, "wall_time_s": time.perf_counter() - t0,
                    "worker": _worker_name(), "worker_peak_rss_mb": _peak_rss_mb()})
        return row


def run_shipped(task: Mapping[str, Any], bundle: SystemBundle, blobs: Mapping[str, bytes]) -> dict[str, Any]:
    """A sweep worker's task: run ``task`` on the shipped system; return its row and files.

    Parameters
    ----------
    task
        As for :func:`execute_run`, plus ``version`` (the driver's fuzzycosim version) and
        ``trajectories`` (return the run's files).
    bundle
        The system (:func:`fuzzycosim.cluster.bundle_system`).
    blobs
        The FMU bytes by SHA-256 (scattered data: each worker holds one copy).

    Returns
    -------
    dict
        ``row`` (the table row, a failed one if the worker has another fuzzycosim version
        or the system cannot be unpacked) and ``files`` (name -> zlib-compressed bytes,
        with ``trajectories``). Nothing of the run stays on the worker's disk.
    """
    mine, theirs = installed_version(), task.get("version")
    if theirs is not None and mine != theirs:
        return {"row": _failed_row(task, f"worker {_worker_name()} has fuzzycosim {mine}, the driver {theirs}; "
                                         f"install the same version everywhere", _worker_name()), "files": {}}
    try:
        system = materialize(bundle, blobs)
    except OrchestratorError as exc:
        return {"row": _failed_row(task, str(exc), _worker_name()), "files": {}}
    files: dict[str, bytes] | None = {} if task.get("trajectories") else None
    root = cache_root()
    row = execute_run({**task, "build_dir": str(root)}, system, files, root / "runs")
    return {"row": row, "files": files or {}}


# ---------------------------------------------------------------------- driver side
def _read_rows(path: Path) -> dict[int, dict[str, Any]]:
    rows: dict[int, dict[str, Any]] = {}
    if not path.exists():
        return rows
    for line in path.read_text().splitlines():
        try:
            row = json.loads(line)
        except ValueError:  # a line cut short by a crash of the driver
            continue
        rows[int(row["run"])] = row
    return rows


def _columns(rows: list[dict[str, Any]], spec: SweepSpec) -> list[str]:
    head = ["run", "system", "point", "seed"] + [p.key for p in spec.params]
    tail = ["status", "error", "wall_time_s", "worker", "worker_peak_rss_mb"]
    metrics: list[str] = []
    for r in rows:
        metrics += [k for k in r if k not in head and k not in tail and k not in metrics]
    return head + metrics + tail


def _metric_columns(rows: list[dict[str, Any]], spec: SweepSpec) -> list[str]:
    fixed = {"run", "system", "point", "seed", "status", "error", *VOLATILE_COLUMNS, *(p.key for p in spec.params)}
    return [c for c in _columns(rows, spec) if c not in fixed]


def write_table(rows: list[dict[str, Any]], spec: SweepSpec, out_dir: Path) -> list[Path]:
    """``results.parquet`` and ``results.csv``, one row per run, in run order."""
    import pyarrow as pa
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    rows = sorted(rows, key=lambda r: r["run"])
    cols = _columns(rows, spec)
    types = {"run": pa.int64(), "point": pa.int64(), "seed": pa.int64(), "system": pa.string(),
             "status": pa.string(), "error": pa.string(), "worker": pa.string()}
    schema = pa.schema([(c, types.get(c, pa.float64())) for c in cols])
    table = pa.Table.from_pylist([{c: r.get(c) for c in cols} for r in rows], schema=schema)
    for name, write in (("results.parquet", pq.write_table), ("results.csv", pacsv.write_csv)):
        with open_new(out_dir / name) as fh:  # a link planted at the name is replaced, not followed
            write(table, fh)
    return [out_dir / "results.parquet", out_dir / "results.csv"]


def read_table(out_dir: Path) -> list[dict[str, Any]]:
    """The rows of a sweep's ``results.parquet``."""
    import pyarrow.parquet as pq

    return pq.read_table(Path(out_dir) / "results.parquet").to_pylist()


def sweep_units(spec: SweepSpec, fmu_dir: Path) -> dict[str, str]:
    """Units of the swept parameters (from the FMUs' model descriptions) and of the metrics
    (from their definitions): the axis labels of the summary figure."""
    units: dict[str, str] = {}
    for name in spec.systems:
        system = load_system(name)
        for m in (*system.study.metrics, *spec.metrics):
            units.setdefault(m.name, m.unit)
        for p in spec.params:
            inst, _, var = p.key.partition(".")
            comp = system.components.get(inst)
            if comp is None or p.key in units:
                continue
            try:
                v = load_image(system.resolve_fmu(comp.fmu, fmu_dir)).variables.get(var)
            except OrchestratorError:
                continue
            if v is not None and getattr(v, "unit", None):
                units[p.key] = v.unit
    return units


def _axis(name: str, units: dict[str, str]) -> str:
    unit = units.get(name, "")
    return f"{name} [{unit}]" if unit and unit != "1" else name


def plot_sweep(rows: list[dict[str, Any]], spec: SweepSpec, path: Path, metric_names: list[str],
               units: dict[str, str] | None = None) -> Path | None:
    """Summary figure: each metric against each swept parameter (one colour per system),
    and the metric's distribution over seeds (or over all runs) per system; axes labelled
    with units (``units``: name -> unit, see :func:`sweep_units`)."""
    units = units or {}
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [r for r in rows if r["status"] == "ok"]
    missing = [m for m in metric_names if ok and all(r.get(m) is None for r in ok)]
    for m in missing:
        # the summary table says n/a for it already; the plot's omission is a detail
        logger.info("sweep: metric %s left out of the summary plot: %s", m, NOT_AVAILABLE)
    metric_names = [m for m in metric_names if m not in missing]
    if not ok or not metric_names:
        return None
    systems = list(dict.fromkeys(r["system"] for r in rows))
    panels = len(spec.params) + 1  # one per swept parameter, then the distribution
    if spec.params:
        ncol = min(6, panels)
        per_metric = -(-panels // ncol)
        nrow = len(metric_names) * per_metric
    else:  # distributions only: the metrics side by side
        ncol = min(4, len(metric_names))
        per_metric = 0
        nrow = -(-len(metric_names) // ncol)
    width = 2.6 * ncol + 1.0 if spec.params else 3.4 * ncol + 0.6
    fig, grid = plt.subplots(nrow, ncol, figsize=(width, 2.3 * nrow + 0.9 if spec.params else 3.2 * nrow + 0.9),
                             squeeze=False)
    for ax in grid.flat[:]:
        ax.set_visible(False)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, m in enumerate(metric_names):
        if spec.params:
            axes = [grid[i * per_metric + k // ncol][k % ncol] for k in range(panels)]
        else:
            axes = [grid[i // ncol][i % ncol]]
        for j, p in enumerate(spec.params):
            ax = axes[j]
            ax.set_visible(True)
            for k, s in enumerate(systems):
                pts = [(r[p.key], r[m]) for r in ok if r["system"] == s and r.get(m) is not None]
                if pts:
                    x, y = zip(*pts, strict=True)
                    ax.plot(x, y, "o", ms=3, alpha=0.7, color=colours[k % len(colours)], label=s)
            ax.set_xlabel(_axis(p.key, units), fontsize=8)
            ax.set_ylabel(_axis(m, units), fontsize=8)
            ax.tick_params(labelsize=7)
            ax.grid(alpha=0.3)
            if i == 0 and j == 0 and len(systems) > 1:
                ax.legend(fontsize=7)
        ax = axes[-1]
        ax.set_visible(True)
        data = [[r[m] for r in ok if r["system"] == s and r.get(m) is not None] for s in systems]
        present = [(s, d) for s, d in zip(systems, data, strict=True) if d]
        if present:
            ax.boxplot([d for _, d in present], showmeans=True)
            ax.set_xticks(range(1, len(present) + 1), [s for s, _ in present], rotation=20, fontsize=7,
                          ha="right")
        ax.set_ylabel(_axis(m, units), fontsize=8)
        ax.set_title("distribution over seeds" if spec.seeds and not spec.params else "distribution over runs",
                     fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)

    failed = len(rows) - len(ok)
    import textwrap

    title = f"sweep of {', '.join(systems)}: {len(rows)} runs, {failed} failed"
    fig.suptitle("\n".join(textwrap.wrap(title, int(18 * width))), fontsize=9)
    fig.tight_layout()
    with open_new(path) as fh:
        fig.savefig(fh, dpi=110, format="png")
    plt.close(fig)
    return path


def _open_client(scheduler: str | None, workers: int | None) -> tuple[Any, Any, dict[str, Any]]:
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise SweepError("sweeps need dask[distributed]: pip install 'dask[distributed]' pyarrow") from None
    cluster = None
    if not logger.isEnabledFor(logging.INFO):  # distributed logs every connection at INFO
        logging.getLogger("distributed").setLevel(logging.WARNING)
        # a lost scheduler is reported in one line by the sweep ("was lost ... --resume")
        logging.getLogger("distributed.client").setLevel(logging.CRITICAL)
    if scheduler:
        try:
            client = Client(scheduler, timeout="20s")
        except (OSError, TimeoutError) as exc:
            raise SweepError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
    else:
        n = workers or os.cpu_count() or 1
        # the workers' scratch space (Dask's global.lock, purge.lock, spilled data) in a
        # folder of this process, removed on every exit path; the worker processes start
        # with Ctrl-C ignored (inherited): the driver alone answers it, and closes them
        previous = signal.getsignal(signal.SIGINT) if _main_thread() else None
        if previous is not None:
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            import dask

            space = str(scratch.make_dir("fcs_dask_"))
            with dask.config.set({"temporary-directory": space}):  # the scheduler's scratch space too
                cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
                                       silence_logs=logging.ERROR, local_directory=space)
        finally:
            if previous is not None:
                signal.signal(signal.SIGINT, previous)
        client = Client(cluster)
    threads = client.nthreads()
    if not threads:
        try:
            client.wait_for_workers(1, timeout=30)
        except TimeoutError:
            client.close()
            raise SweepError(f"the Dask scheduler at {scheduler} has no worker") from None
        threads = client.nthreads()
    if any(t > 1 for t in threads.values()):
        logger.warning("workers with several threads: runs in one worker process are serialized "
                       "(pythonfmu FMUs share the interpreter); start workers with --nthreads 1")
    info = {"kind": "external" if scheduler else "local", "scheduler": client.scheduler.address,
            "workers": len(threads), "threads": sorted(threads.values())}
    return client, cluster, info


def _submit(client: Any, tasks: list[dict[str, Any]], bundles: Mapping[str, SystemBundle],
            blobs: Mapping[str, bytes], digest: str) -> list[Any]:
    """Scatter each FMU and each system once (content-addressed keys, on every worker),
    then submit one task per run that names the data it needs."""
    fmu_futures = client.scatter({f"fcs-fmu-{sha}": data for sha, data in blobs.items()}, broadcast=True,
                                 hash=False)
    system_futures = client.scatter({f"fcs-system-{b.digest}": b for b in bundles.values()}, broadcast=True,
                                    hash=False)
    by_key: dict[str, Any] = {}
    for name, bundle in bundles.items():  # one graph update per system
        mine = [t for t in tasks if t["system"] == name]
        if not mine:
            continue
        needed = {sha: fmu_futures[f"fcs-fmu-{sha}"] for sha in bundle.shas}
        keys = [f"fcs-run-{digest}-{t['run']}" for t in mine]
        futures = client.map(run_shipped, mine, bundle=system_futures[f"fcs-system-{bundle.digest}"], blobs=needed,
                             key=keys, pure=False)
        by_key.update(zip(keys, futures, strict=True))
    return [by_key[f"fcs-run-{digest}-{t['run']}"] for t in tasks]


def _write_trajectory(folder: Path, files: Mapping[str, bytes]) -> None:
    """A run's files as they came back from its worker, under ``OUT/runs/runNNNNN``."""
    make_folder(folder.parent, "trajectory folder")
    make_folder(folder, "trajectory folder")
    for name, data in files.items():
        if name in TRAJECTORY_FILES:  # plain names of our own list: nothing path-like from a worker
            with open_new(folder / name) as fh:
                fh.write(zlib.decompress(data))


def run_sweep(
    spec: SweepSpec,
    out_dir: Path,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    build_dir: Path | None = None,
    resume: bool = False,
    retry_failed: bool = False,
    progress: bool = True,
    on_row: Callable[[dict[str, Any]], None] | None = None,
    max_runs: int = MAX_RUNS,
) -> dict[str, Any]:
    """Run a sweep; write its table, metadata and summary plot; return ``sweep.json``.

    Parameters
    ----------
    spec
        The sweep.
    out_dir
        Output folder (``rows.jsonl``, ``results.parquet``, ``results.csv``,
        ``sweep.json``, ``summary.png``; ``runs/`` with ``trajectories``).
    scheduler
        Address of a running Dask scheduler (``tcp://HOST:PORT``); None starts a
        ``LocalCluster`` of ``workers`` processes (default: one per core).
    resume
        Keep the rows already in ``out_dir`` (same specification and inputs required)
        and run only the missing ones.
    retry_failed
        With ``resume``: run the failed rows again too.
    on_row
        Called in the driver with each row as it arrives (after it is on disk).
    max_runs
        Largest number of runs accepted (counted before any is built).

    Raises
    ------
    SweepError
        Invalid specification, too many runs, unreachable scheduler, ``resume`` of a
        different sweep (other specification, or a system file, designed gain or FMU
        changed since), or an interrupt (the finished rows are kept; ``resume``
        finishes the rest).
    VersionMismatch
        A worker has another version of fuzzycosim, or none.
    """
    from fuzzycosim.app import design_overrides, ensure_built, ensure_design

    build_dir = Path(build_dir) if build_dir is not None else Path.cwd() / "build"
    out_dir = Path(out_dir)
    t_start = time.perf_counter()
    check_size(spec, max_runs)  # before anything is built
    fmu_dir = build_dir / "fmus"
    ensure_built(fmu_dir)
    bundles: dict[str, SystemBundle] = {}
    blobs: dict[str, bytes] = {}
    inputs: dict[str, Any] = {}
    for name in spec.systems:  # build and design in the driver, once; ship the result
        system = load_system(name)
        gains = design_overrides(ensure_design(system, build_dir)) if system.study.design else {}
        bundles[name], fmu_bytes = bundle_system(name, system, fmu_dir, gains)
        blobs.update(fmu_bytes)
        inputs[name] = input_hashes(system, fmu_dir, gains)
    runs = expand_runs(spec, fmu_dir, max_runs)
    with RunFolder(out_dir, "sweep"):  # one sweep at a time writes into a folder
        return _sweep_in_folder(spec, out_dir, runs, inputs, bundles, blobs, t_start, scheduler=scheduler,
                                workers=workers, build_dir=build_dir, resume=resume, retry_failed=retry_failed,
                                progress=progress, on_row=on_row)


def _sweep_in_folder(spec: SweepSpec, out_dir: Path, runs: list[dict[str, Any]], inputs: dict[str, Any],
                     bundles: dict[str, SystemBundle], blobs: dict[str, bytes], t_start: float, *,
                     scheduler: str | None, workers: int | None, build_dir: Path, resume: bool,
                     retry_failed: bool, progress: bool,
                     on_row: Callable[[dict[str, Any]], None] | None) -> dict[str, Any]:
    """The part of :func:`run_sweep` that writes into the (locked) output folder."""
    from fuzzycosim.app import VERSIONED, versions

    meta_path, rows_path = out_dir / "sweep.json", out_dir / "rows.jsonl"
    digest = hashlib.sha256(json.dumps({"specification": spec.to_dict(), "inputs": inputs},
                                       sort_keys=True).encode()).hexdigest()[:12]
    done: dict[int, dict[str, Any]] = {}
    if resume:
        try:
            previous = json.loads(read_limited(meta_path, 64 << 20))
        except (OrchestratorError, ValueError):
            raise SweepError(f"--resume: {meta_path} is missing or unreadable; nothing to resume") from None
        if previous.get("specification") != json.loads(json.dumps(spec.to_dict())):
            raise SweepError(f"--resume: {out_dir} holds a different sweep (specification {previous.get('digest')}, "
                             f"this one {digest}); give the same options or another --out")
        if previous.get("digest") != digest:
            raise SweepError(f"--resume: the inputs of the sweep in {out_dir} changed since it began "
                             f"({describe_change(previous.get('inputs'), inputs)}); its rows would mix two models: "
                             "run it again without --resume or give another --out")
        done = {k: v for k, v in _read_rows(rows_path).items()
                if k < len(runs) and not (retry_failed and v["status"] != "ok")}
    else:
        rows_path.unlink(missing_ok=True)
        for stale in ("results.parquet", "results.csv", "summary.png"):
            (out_dir / stale).unlink(missing_ok=True)
        if (out_dir / "runs").is_symlink():
            raise UnsafePathError(f"{out_dir / 'runs'} is a symbolic link; refusing to clear or write through it")
        for stale in (out_dir / "runs").glob("run[0-9][0-9][0-9][0-9][0-9]"):  # trajectories of an earlier sweep
            shutil.rmtree(stale, ignore_errors=True)
    version = installed_version()
    meta: dict[str, Any] = {"digest": digest, "specification": spec.to_dict(), "inputs": inputs,
                            "versions": versions((*VERSIONED, "dask", "distributed", "pyarrow")),
                            "runs": len(runs), "status": "running",
                            "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "out": str(out_dir)}
    write_json_atomic(meta_path, meta)
    todo = [r for r in runs if r["run"] not in done]
    metrics = [asdict(m) for m in spec.metrics]
    tasks = [dict(r, stop=spec.stop, metrics=metrics, record_decimation=spec.record_decimation, version=version,
                  trajectories=spec.trajectories) for r in todo]
    logger.info("sweep %s: %d runs, %d already done", digest, len(runs), len(done))
    rows = dict(done)
    interrupted = False
    lost: str | None = None  # why the cluster was lost (an interruption: --resume finishes)
    cluster_info: dict[str, Any] = {}
    t_runs = time.perf_counter()
    if tasks:
        client, cluster, cluster_info = _open_client(scheduler, workers)
        try:
            check_versions(client)
            futures = _submit(client, tasks, bundles, blobs, digest)
        except BaseException:
            client.close()
            if cluster is not None:
                cluster.close()
            raise
        from dask.distributed import as_completed
        from tqdm import tqdm

        bar = tqdm(total=len(runs), initial=len(done), desc=f"sweep {digest}", unit="run", disable=not progress,
                   dynamic_ncols=True)
        by_key = {f.key: t for f, t in zip(futures, tasks, strict=True)}
        pending = {f.key: f for f in futures}
        completed = as_completed(futures)
        del futures  # a finished run's result is released once it is on the driver's disk
        try:
            with open_new(rows_path, "a", encoding="utf-8") as journal:
                for fut in completed:
                    task = by_key[fut.key]
                    files: dict[str, bytes] = {}
                    try:
                        out = fut.result()
                        row, files = out["row"], out["files"]
                    except (CancelledError, OSError, TimeoutError) as exc:  # the cluster went away
                        lost = _lost_text(scheduler, exc)
                        break
                    except Exception as exc:  # KilledWorker and the like: the run itself never finished
                        row = _failed_row(task, f"{type(exc).__name__}: {exc}")
                    pending.pop(fut.key, None)
                    del fut
                    if row["run"] in rows and rows[row["run"]]["status"] == "ok":
                        continue  # delivered once by Dask; guard the table anyway
                    if files:
                        _write_trajectory(out_dir / "runs" / f"run{row['run']:05d}", files)
                    rows[row["run"]] = row
                    journal.write(json.dumps(row) + "\n")
                    journal.flush()
                    bar.update(1)
                    if row["status"] != "ok":
                        bar.write(f"run {row['run']} ({row['system']}) failed: {row['error']}")
                    if on_row is not None:
                        on_row(row)
        except KeyboardInterrupt:
            interrupted = True
            _quietly(client.cancel, list(pending.values()))
        finally:
            bar.close()
            if lost:  # nothing to say to a scheduler that is gone: close without its complaints
                logging.getLogger("distributed").setLevel(logging.CRITICAL)
            _quietly(client.close, timeout=5 if lost else None)
            if cluster is not None:
                _quietly(cluster.close)
        interrupted = interrupted or bool(lost)
    wall = time.perf_counter() - t_start
    ordered = [rows[k] for k in sorted(rows)]
    n_ok = sum(r["status"] == "ok" for r in ordered)
    meta.update({
        "status": "interrupted" if interrupted else "complete",
        "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "cluster": cluster_info,
        "wall_time_s": wall,
        "run_phase_wall_time_s": time.perf_counter() - t_runs,
        "rows": len(ordered), "ok": n_ok, "failed": len(ordered) - n_ok,
        "runs_per_second": (len(tasks) / (time.perf_counter() - t_runs)) if tasks and not interrupted else None,
    })
    if ordered:
        write_table(ordered, spec, out_dir)
        metric_names = _metric_columns(ordered, spec)
        try:
            units = sweep_units(spec, build_dir / "fmus")
        except OrchestratorError as exc:  # labels without units rather than no figure
            logger.warning("sweep: units unavailable for the summary plot: %s", exc)
            units = {}
        plot = plot_sweep(ordered, spec, out_dir / "summary.png", list(spec.plot_metrics) or metric_names[:4],
                          units)
        meta["summary_plot"] = plot.name if plot else None
        meta["summary"] = summarize(ordered, metric_names)
    write_json_atomic(meta_path, meta)
    if lost:
        raise SweepError(f"{lost}: {len(ordered)} of {len(runs)} runs are in {out_dir}; "
                         "run the same command with --resume to finish")
    if interrupted:
        raise SweepInterrupted(f"interrupted: {len(ordered)} of {len(runs)} runs are in {out_dir}; "
                               "run the same command with --resume to finish")
    return meta


#: the summary's entry of a metric no successful run has a value of (as ``run`` says it)
NOT_AVAILABLE = "n/a (the metric's window lies beyond the end of the run)"


def summarize(rows: list[dict[str, Any]], metric_names: list[str]) -> dict[str, dict[str, dict[str, Any]]]:
    """Per system and metric: count, mean, std, min, median, max over the successful runs.

    A metric that no successful run could evaluate (its window lies beyond the stop time:
    :func:`~fuzzycosim.orchestrator.metrics.compute_metrics` gives it no value) is kept, as
    ``{"n": 0, "note": NOT_AVAILABLE}``, rather than left out.
    """
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for s in dict.fromkeys(r["system"] for r in rows):
        ok = [r for r in rows if r["system"] == s and r["status"] == "ok"]
        for m in metric_names:
            vals = np.array([r[m] for r in ok if r.get(m) is not None], dtype=float)
            vals = vals[np.isfinite(vals)]
            if ok and all(r.get(m) is None for r in ok):
                out.setdefault(s, {})[m] = {"n": 0, "note": NOT_AVAILABLE}
            elif vals.size:
                out.setdefault(s, {})[m] = {"n": int(vals.size), "mean": float(vals.mean()),
                                            "std": float(vals.std(ddof=1)) if vals.size > 1 else 0.0,
                                            "min": float(vals.min()), "median": float(np.median(vals)),
                                            "max": float(vals.max())}
    return out
