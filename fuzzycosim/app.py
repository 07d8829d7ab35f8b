"""The application layer: build, design, run a study, write ``run.json``.

What ``fuzzycosim`` does with a system, as functions the CLI, sweeps, benchmarks and
user code share: :func:`ensure_built` (FMUs, incremental), :func:`ensure_design` (the
LMI gain design of a system, recorded), :func:`run_system` (one run with recording,
metrics, ``run.json`` and plots), :func:`pack_systems` (every system as ``.ssp``) and
:func:`export_loop` (a system as one FMU). The engine (``fuzzycosim.orchestrator``) knows
FMUs only through FMI; this layer is where the FMU builder (``fuzzycosim.fmus``) and the
design recipes (``fuzzycosim.systems``) meet it.
"""

from __future__ import annotations

import errno
import json
import logging
import os
import platform
import re
import time
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from fuzzycosim.orchestrator import scratch
from fuzzycosim.orchestrator.binding import bind
from fuzzycosim.orchestrator.errors import FMUError, OrchestratorError
from fuzzycosim.orchestrator.execution import Execution
from fuzzycosim.orchestrator.loader import available_systems, load_system
from fuzzycosim.orchestrator.metrics import compute_metrics
from fuzzycosim.orchestrator.observer import ProgressObserver, Recorder
from fuzzycosim.orchestrator.plots import plot_run, read_results_csv
from fuzzycosim.orchestrator.structure import MetricSpec, SystemStructure, evaluate_number, safe_name

from .runfolder import FolderInUseError, RunFolder, make_folder, read_limited, write_atomic

__all__ = ["DEFAULT_MAX_STEPS", "AppError", "FolderInUseError", "RunInterrupted", "RunResult", "Workspace",
           "design_overrides", "ensure_built", "ensure_design", "export_loop", "pack_systems", "run",
           "run_study", "run_system", "safe_name", "versions", "warm_kernels"]

logger = logging.getLogger("fuzzycosim")
#: what a command is doing, for the person waiting (the CLI shows it unless --no-progress)
progress_log = logging.getLogger("fuzzycosim.progress")
#: rough compilation time of the model kernels of one FMU on a first run, s (an FMU vendors
#: its own copy of the kernels; measured with pendulum-ffb's four FMUs on a 2-core x86-64 machine)
KERNEL_COMPILE_S_PER_FMU = 10.0

#: runs of more base steps are refused unless asked for (``--max-steps``): 1e8 steps are
#: about 3 h of simulated time at the paper's 1e-4 s and days of wall-clock time
DEFAULT_MAX_STEPS = 100_000_000
#: a results file beyond this size (bytes, estimated) is announced before the run
LARGE_RESULTS_BYTES = 2_000_000_000


def _os_error_text(exc: OSError, path: Path) -> str:
    if exc.errno in (errno.ENOSPC, errno.EDQUOT):
        return f"disk full: cannot write {path}"
    if exc.errno == errno.EFBIG:
        return f"disk full (file size limit reached): cannot write {path}"
    return f"cannot write {exc.filename or path}: {exc.strerror or exc}"

class AppError(OrchestratorError):
    """A command cannot be carried out; the message is shown as is."""


class RunInterrupted(AppError):  # noqa: N818 - an outcome, not an error
    """A run ended by Ctrl-C; what was recorded is kept (exit status 130 in the CLI)."""


@dataclass(frozen=True)
class Workspace:
    """Where builds, designs and runs go: ``<root>/build`` and ``<root>/runs``.

    The default root is the current folder (never the installed package); the CLI's
    ``--workspace DIR`` and the ``workspace=`` argument of :func:`run` choose another.
    """

    root: Path

    @classmethod
    def at(cls, root: str | Path | None = None) -> Workspace:
        """The workspace at ``root`` (default: the current folder), as an absolute path."""
        return cls(Path(root if root is not None else Path.cwd()).resolve())

    @property
    def build(self) -> Path:
        """Build folder: ``fmus/``, ``design/``, ``systems/`` (packed ``.ssp``), ``loops/``."""
        return self.root / "build"

    @property
    def fmus(self) -> Path:
        return self.build / "fmus"

    @property
    def runs(self) -> Path:
        """Run folders, one per system (``runs/<system>``) and ``runs/sweeps/``."""
        return self.root / "runs"


@dataclass
class RunResult:
    """The outcome of one run (:func:`run`), as python-control returns its responses.

    Attributes
    ----------
    system : str
        The system's name.
    time : ndarray, shape (n,)
        Recording times, s.
    signals : dict of str to ndarray, shape (n,)
        Every recorded variable (``instance.variable``).
    units : dict of str to str or None
        Unit of each recorded variable (from the FMUs' model descriptions; None: it declares none).
    metrics : dict
        The study's metrics (name -> value).
    status : str
        ``ok``, ``failed`` or ``interrupted``.
    info : dict
        The run's ``run.json``.
    out_dir : Path
        Folder holding ``results.csv`` and ``run.json``.
    """

    system: str
    time: np.ndarray
    signals: dict[str, np.ndarray]
    units: dict[str, str | None]
    metrics: dict[str, Any]
    status: str
    info: dict[str, Any]
    out_dir: Path

    def __getitem__(self, name: str) -> np.ndarray:
        """One recorded variable: ``result["plant.angle"]``."""
        try:
            return self.signals[name]
        except KeyError:
            raise KeyError(f"{name!r} was not recorded; recorded: {', '.join(self.signals)}") from None

    def to_pandas(self) -> Any:
        """The recorded signals as a pandas DataFrame indexed by time, shape (n, signals).

        pandas is optional: ``pip install 'fuzzycosim[pandas]'``. The units are in
        ``frame.attrs["units"]``.

        Raises
        ------
        AppError
            pandas is not installed.
        """
        try:
            import pandas as pd  # optional dependency: imported on use
        except ImportError:
            raise AppError("RunResult.to_pandas() needs pandas: pip install 'fuzzycosim[pandas]' "
                           "(or pandas itself)") from None

        frame = pd.DataFrame(self.signals, index=pd.Index(self.time, name="time [s]"))
        frame.attrs["units"] = dict(self.units)
        return frame

    def plot(self, names: list[str] | None = None, ax: Any = None, file: str | Path | None = None) -> Any:
        """Plot recorded variables against time, labelled with their units; return the axes.

        Parameters
        ----------
        names : list of str, optional
            Recorded variables to plot (default: all).
        ax : matplotlib Axes, optional
            Axes to draw into (default: a new figure).
        file : str or Path, optional
            Also save the figure there (format from the suffix, e.g. ``.png``, ``.pdf``).
            Without it nothing is shown or saved: call ``matplotlib.pyplot.show()`` in an
            interactive session, or pass ``file``.
        """
        import matplotlib.pyplot as plt  # imported on use: plotting is optional

        if ax is None:
            _, ax = plt.subplots(figsize=(7, 3.5))
        for name in names or list(self.signals):
            unit = self.units.get(name, "")
            ax.plot(self.time, self[name], label=f"{name} [{unit}]" if unit and unit != "1" else name)
        ax.set_xlabel("time [s]")
        ax.legend(fontsize="small")
        ax.set_title(self.system)
        if file is not None:
            ax.figure.tight_layout()
            ax.figure.savefig(Path(file), dpi=110)
            logger.info("wrote %s", file)
        return ax


VERSIONED = ("fuzzycosim", "fmpy", "pythonfmu", "numpy", "scipy", "cvxpy")


def versions(packages: tuple[str, ...] = VERSIONED) -> dict[str, str]:
    """Python, platform and the installed versions of ``packages`` (run.json, sweep.json)."""
    out = {"python": platform.python_version(), "platform": platform.platform()}
    for pkg in packages:
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "not installed"
    return out


def ensure_built(fmu_dir: Path, force: bool = False, runtime: str = "fuzzycosim",
                 fmi_version: str = "2.0", on_result: Any = None) -> list[Any]:
    """Build (incrementally) every FMU into ``fmu_dir``; raise AppError on failure.

    ``on_result`` is called with each FMU's ``BuildResult`` as soon as it is built or found up
    to date; what is built is also said on the ``fuzzycosim.progress`` logger.
    """
    from fuzzycosim.fmus.builder import BuildError, build_all

    try:
        return build_all(fmu_dir, force=force, runtime=runtime, fmi_version=fmi_version, on_result=on_result)
    except BuildError as exc:
        raise AppError(f"build failed: {exc}") from None


def warm_kernels(fmu_dir: Path, names: list[str] | None = None, steps: int = 3) -> dict[str, float]:
    """Compile (or load from the cache) the model kernels of every bundled system's FMUs.

    Each system is initialized and stepped ``steps`` times with its FMUs from ``fmu_dir``
    (default parameters, no design), which compiles the kernels of the FMUs' own vendored
    code with the argument types of a real run and stores them in the per-user cache
    (:mod:`controllers.jit`): the first ``run`` afterwards pays no compilation.

    Parameters
    ----------
    fmu_dir : Path
        Folder of the built FMUs.
    names : list of str, optional
        Systems to warm (default: every bundled system).
    steps : int
        Steps of the slowest component per system.

    Returns
    -------
    dict
        Wall time per system, s (NaN for a system that failed to start; warming is best
        effort and never fails the build).
    """
    out: dict[str, float] = {}
    for name in names or available_systems():
        t0 = time.perf_counter()
        try:
            system = load_system(name)
            period = int(np.lcm.reduce([c.decimation for c in system.components.values()]))
            stop = steps * period * system.step_size
            ex = Execution(system, fmu_dir, stop_time=stop)
            try:
                ex.initialize()
                ex.step_until(stop)
            finally:
                ex.close()
            out[name] = time.perf_counter() - t0
        except (OrchestratorError, OSError, ValueError) as exc:
            logger.info("warming %s: %s", name, exc)
            out[name] = float("nan")
    return out


#: the FMUs' copies of controllers.jit seen by announce_kernel_compilation (stepped since)
_STEPPED_JIT: set[str] = set()


def announce_kernel_compilation(label: str) -> int:
    """Say (``fuzzycosim.progress``) that model kernels are about to be compiled, if any are.

    Looks at every loaded copy of :mod:`controllers.jit` (each FMU vendors one): those with
    kernels that have no machine code in the on-disk cache yet are compiled on their first
    call. Returns the number of such copies (0: nothing to compile, nothing said).
    """
    import sys

    count = 0
    for mod_name, module in list(sys.modules.items()):
        if mod_name in _STEPPED_JIT:  # its FMU has run in this process: what it calls is compiled
            continue
        if mod_name.endswith("controllers.jit") and hasattr(module, "uncached"):
            _STEPPED_JIT.add(mod_name)
            try:
                count += int(module.uncached()) > 0
            except Exception:  # noqa: BLE001 - an estimate only
                continue
    if count:
        progress_log.info("%s: compiling model kernels (first run only, about %.0f s)", label,
                          count * KERNEL_COMPILE_S_PER_FMU)
    return count


def design_overrides(record: dict[str, Any]) -> dict[str, float]:
    """A design record's gains as parameter overrides ``{component.parameter: value}``."""
    return {f"{record['component']}.{k}": v for k, v in record["parameters"].items()}


def ensure_design(system: SystemStructure, build_dir: Path, force: bool = False) -> dict[str, Any]:
    """Run or reuse the system's gain design; return its record (parameters, report)."""
    from fuzzycosim.controllers import ControllerError
    from fuzzycosim.systems.designs import design_system

    assert system.study.design is not None
    spec = dict(system.study.design)
    for key in ("recipe", "component"):
        if key not in spec:
            raise AppError(f"system {system.name}: design needs {key!r}")
    comp = spec["component"]
    if comp not in system.components:
        raise AppError(f"system {system.name}: design component {comp!r} does not exist")
    plant = spec.get("plant")
    plant_params = dict(system.components[plant].parameters) if plant in system.components else {}
    for k, v in list(spec.items()):
        if isinstance(v, str) and k not in ("recipe", "component", "plant"):
            spec[k] = evaluate_number(v, f"system {system.name}: design {k}")
    for what, values in (("plant parameter", plant_params), ("design setting", spec)):
        for k, v in values.items():
            if isinstance(v, float) and not np.isfinite(v):
                raise AppError(f"system {system.name}: {what} {k} = {v!r} is not finite; "
                               "the design needs finite values")
    try:
        return design_system(system.name, spec, plant_params, build_dir, force=force)
    except KeyError as exc:
        raise AppError(f"system {system.name}: {exc.args[0]}") from None
    except ControllerError as exc:
        raise AppError(f"design of {system.name} failed: {exc}") from None


def run_system(name: str | Path | SystemStructure, **kwargs: Any) -> dict[str, Any]:
    """:func:`run_study` returning only its ``run.json`` (the CLI's and the sweeps' form)."""
    return run_study(name, **kwargs).info


def run_study(
    name: str | Path | SystemStructure,
    *,
    out_dir: Path | None = None,
    stop: float | None = None,
    step: float | None = None,
    algorithm: str | None = None,
    plot: bool = False,
    sets: dict[str, float] | None = None,
    progress: bool = True,
    build_dir: Path | None = None,
    scenario: Path | None = None,
    realtime: float | None = None,
    init_tolerance: float | None = None,
    record_decimation: int | None = None,
    metrics: list[MetricSpec] | None = None,
    build: bool = True,
    workspace: str | Path | None = None,
    max_steps: int | None = DEFAULT_MAX_STEPS,
    fmi: str = "2.0",
) -> RunResult:
    """Build if needed, design if needed, run a system, write results; return them.

    ``out_dir`` defaults to ``runs/<system>`` and ``build_dir`` to ``build/`` of ``workspace``
    (default: the current folder, :class:`Workspace`).
    ``record_decimation`` replaces the system's (record every n-th base step);
    ``metrics`` are added to the system's declared metrics (same name: replaced).
    ``build=False`` uses the FMUs and designs as they are (sweep workers: the driver
    builds once; a long-lived worker must not rebuild from modules it imported earlier).
    ``max_steps`` refuses runs of more base steps (``None``: no limit). The output folder
    is locked for the run (:class:`~fuzzycosim.runfolder.RunFolder`); its ``run.json``
    says ``running`` from before the first step and is replaced at the end.

    ``name`` may also be a loaded :class:`SystemStructure` (a sweep worker's shipped system).
    ``fmi="3.0"`` runs the project's components as their FMI 3.0 builds (``build/fmus/3.0``).

    Raises
    ------
    OrchestratorError
        Any failure; once the run has started, the partial ``results.csv`` and a
        ``run.json`` with ``status: failed`` are kept in ``out_dir``.
    FolderInUseError
        Another run writes into ``out_dir``.
    """
    system = name if isinstance(name, SystemStructure) else load_system(name)
    ws = Workspace.at(workspace)
    build_dir = Path(build_dir) if build_dir is not None else ws.build
    if fmi not in ("2.0", "3.0"):
        raise AppError(f"FMI version {fmi!r} is not 2.0 or 3.0")
    fmu_dir = build_dir / "fmus" if fmi == "2.0" else build_dir / "fmus" / "3.0"
    out_dir = Path(out_dir) if out_dir is not None else ws.runs / safe_name(system.name)
    if build:
        ensure_built(fmu_dir, fmi_version=fmi)
    overrides: dict[str, float] = {}
    design_record = None
    if system.study.design:
        design_record = ensure_design(system, build_dir)
        overrides.update(design_overrides(design_record))
    driven = {c.target: c.source for c in system.connections}
    for key in sets or {}:
        if key in driven:
            raise AppError(f"--set {key}: that input is driven by the connection {driven[key]} -> {key}; "
                           "set a parameter or an unconnected input")
    overrides.update(sets or {})
    bound = bind(system, fmu_dir)
    _check_sets(bound, sets or {})
    loose = {ref: {"start": v, "from": where} for ref, (v, where) in bound.unconnected_inputs().items()
             if ref not in (sets or {})}
    silent = {r: d for r, d in loose.items() if d["from"] == "FMU default"}  # not set by the system file
    if silent:
        logger.warning("%s: %d input%s connected to nothing, held at the FMU's start value: %s", system.name,
                       len(silent), " is" if len(silent) == 1 else "s are",
                       ", ".join(f"{r} = {d['start']}" for r, d in silent.items()))
    execution = Execution(
        system, fmu_dir, step_size=step, stop_time=stop, algorithm=algorithm,
        parameter_overrides=overrides, init_tolerance=init_tolerance,
    )
    if max_steps is not None and execution.n_steps > max_steps:
        raise AppError(
            f"system {system.name}: {execution.n_steps} base steps ({execution.stop_time:g} s at "
            f"{execution.step_size:g} s) exceed the limit of {max_steps} (--max-steps to allow more)"
        )
    folder = RunFolder(out_dir)
    try:
        return _run_in_folder(system, execution, folder, design_record, loose, metrics=metrics, plot=plot,
                              progress=progress, scenario=scenario, realtime=realtime,
                              record_decimation=record_decimation, stop=stop, step=step,
                              algorithm=algorithm, build_dir=build_dir)
    finally:
        folder.release()


def _check_sets(bound: Any, sets: dict[str, float]) -> None:
    """Refuse a ``--set`` of an unknown component or variable, with did-you-mean and the settable names."""
    from fuzzycosim.orchestrator.loader import did_you_mean

    for key in sets:
        inst, _, var = key.partition(".")
        if inst not in bound.images:
            raise AppError(f"--set {key}: system {bound.system.name} has no component {inst!r}"
                           f"{did_you_mean(inst, list(bound.images))}; components: {', '.join(bound.images)}")
        img = bound.images[inst]
        if var not in img.variables:
            settable = [n for n, v in img.variables.items() if v.causality in ("parameter", "input")]
            shown = ", ".join(settable[:40]) + (f", ... ({len(settable)} in all)" if len(settable) > 40 else "")
            raise AppError(f"--set {key}: FMU {img.md.modelName} (component {inst}) has no variable {var!r}"
                           f"{did_you_mean(var, list(img.variables))}; its parameters and inputs: {shown}")


def _run_in_folder(system: SystemStructure, execution: Execution, folder: RunFolder,
                   design_record: dict[str, Any] | None, unconnected: dict[str, Any], *,
                   metrics: list[MetricSpec] | None,
                   plot: bool, progress: bool, scenario: Path | None, realtime: float | None,
                   record_decimation: int | None, stop: float | None, step: float | None,
                   algorithm: str | None, build_dir: Path) -> RunResult:
    out_dir = folder.path
    folder.clear_previous()
    study = system.study
    recorder = Recorder(study.record, record_decimation or study.record_decimation, out_dir / "results.csv")
    metric_specs = {m.name: m for m in system.study.metrics}
    metric_specs.update({m.name: m for m in metrics or []})
    execution.add_observer(recorder)
    scenario_info = None
    if scenario is not None:
        from fuzzycosim.orchestrator.loader import resolve_bundled
        from fuzzycosim.orchestrator.scenario import ScenarioRunner, load_scenario

        sc = load_scenario(resolve_bundled(scenario, "scenario"))  # a file, or a bundled scenario's name
        execution.add_manipulator(ScenarioRunner(sc))
        scenario_info = sc.to_dict()
    pacer = None
    if realtime is not None:
        from fuzzycosim.orchestrator.observer import RealTimePacer

        pacer = RealTimePacer(realtime)
        execution.add_observer(pacer)
    cold = []
    bar = ProgressObserver(system.name, enabled=progress,
                           before_steps=lambda: cold.append(announce_kernel_compilation(system.name)),
                           after_first_period=lambda s: progress_log.info(
                               "%s: model kernels compiled in %.0f s", system.name, s) if any(cold) else None)
    execution.add_observer(bar)
    info: dict[str, Any] = {
        "system": system.name,
        "description": system.description,
        "source": str(system.source) if system.source else None,
        "structure": system.to_dict(),
        "versions": versions(),
        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "design": design_record,
        "scenario": scenario_info,
        "unconnected_inputs": unconnected,
    }
    rows = execution.n_steps // recorder.decimation + 1
    csv_bytes = rows * 20 * (1 + len(system.study.record) * 4)
    if csv_bytes > LARGE_RESULTS_BYTES:
        logger.warning("%s: %d rows will be recorded (results.csv of the order of %.0f GB); "
                       "record fewer signals or set a record decimation", system.name, rows, csv_bytes / 1e9)
    folder.write_record({**info, "status": "running", "pid": os.getpid()})
    t0 = time.perf_counter()
    error: BaseException | None = None
    try:
        execution.run()
    except (OrchestratorError, KeyboardInterrupt) as exc:
        error = exc
    except OSError as exc:  # results.csv could not be written (disk full, file removed)
        error = AppError(_os_error_text(exc, out_dir / "results.csv"))
    except BaseException as exc:  # anything else: recorded as failed, then passed on
        error = exc
    wall = time.perf_counter() - t0
    info.update(execution.metadata())
    info["wall_time_s"] = wall
    info["simulated_time_s"] = execution.time
    info["real_time_factor"] = execution.time / wall if wall > 0 else None
    info["steps"] = execution.step_index
    if bar.first_period_s is not None:
        info["first_period_wall_s"] = bar.first_period_s
    if pacer is not None:
        info["realtime_target"] = realtime
        info["realtime_achieved"] = pacer.achieved
    info["results"] = "results.csv"
    units = execution.describe(recorder.names)
    info["columns"] = [{"name": "time", "unit": "s", "description": "simulation time", "type": "Real"},
                       *({"name": n, **units[n]} for n in recorder.names)]
    if error is None:
        info["status"] = "ok"
        info["metrics"] = compute_metrics(list(metric_specs.values()), recorder.as_dict())
    else:
        interrupted = isinstance(error, KeyboardInterrupt)
        info["status"] = "interrupted" if interrupted else "failed"
        info["error"] = str(error) or type(error).__name__
        if interrupted:
            info["error"] = (f"terminated ({scratch.termination_signal()})" if scratch.terminated()
                             else "interrupted (Ctrl-C)")
        if isinstance(error, FMUError):
            info["fmu_log"] = error.log[-20:]
        info["metrics"] = {}
    try:
        folder.write_record(info)
    except OSError as exc:  # disk full: a short record rather than one left saying "running"
        short = {k: info.get(k) for k in ("system", "started", "steps", "simulated_time_s", "status", "error")}
        if error is None:
            error = AppError(_os_error_text(exc, out_dir / "run.json"))
            short.update(status="failed", error=str(error))
        try:
            folder.write_record(short)
        except OSError:
            logger.warning("%s: cannot write %s", system.name, out_dir / "run.json")
    if error is not None:
        if isinstance(error, KeyboardInterrupt):
            what = "terminated" if scratch.terminated() else "interrupted"
            raise RunInterrupted(
                f"{what} at t = {execution.time:g} s; partial results in {out_dir}"
            ) from None
        raise error
    if plot:
        compare = {}
        for spec in system.study.plots:
            other = spec.compare_with
            if other and other not in compare:
                other_dir = make_folder(out_dir / "compare", "comparison folder") / safe_name(other)
                other_info = _read_json(other_dir / "run.json")
                if not _same_experiment(other_info, info):
                    progress_log.info("%s: running %s for the comparison figure (%s)", system.name, other,
                                      ", ".join(f"{s.file}" for s in system.study.plots if s.compare_with == other))
                    run_system(other, out_dir=other_dir, stop=stop, step=step,
                               algorithm=algorithm, progress=progress, build_dir=build_dir,
                               scenario=scenario)
                compare[other] = read_results_csv(other_dir / "results.csv")
        info["plots"] = [p.name for p in plot_run(system.study.plots, recorder.as_dict(), out_dir,
                                                   system.name, compare)]
        folder.write_record(info)
    data = recorder.as_dict()
    return RunResult(system.name, data.pop("time"), data, {n: units[n]["unit"] for n in recorder.names},
                     info["metrics"], info["status"], info, out_dir)


def run(
    system: str | Path,
    *,
    stop: float | None = None,
    step: float | None = None,
    algorithm: str | None = None,
    set: dict[str, float] | None = None,  # noqa: A002 - the CLI's --set
    scenario: str | Path | None = None,
    out: str | Path | None = None,
    workspace: str | Path | None = None,
    plot: bool = False,
    progress: bool = False,
    fmi: str = "2.0",
) -> RunResult:
    """Run a system as ``fuzzycosim run`` does: build and design when needed, then co-simulate.

    Parameters
    ----------
    system : str or Path
        A bundled system's name (``pendulum-ffb``), a YAML file, an ``.ssd`` or an ``.ssp``.
    stop, step : float, optional
        Stop time and base step, s (default: the system's).
    algorithm : {"gauss-seidel", "jacobi"}, optional
    set : dict, optional
        Parameter or input start values ``{"instance.variable": value}`` (``--set``).
    scenario : str or Path, optional
        A timed-event file (libcosim's scenario format) or a bundled scenario's name
        (``"pendulum-step-disturbance"``).
    out : str or Path, optional
        Run folder (default ``<workspace>/runs/<system>``).
    workspace : str or Path, optional
        Folder of ``build/`` and ``runs/`` (default: the current folder).
    plot, progress : bool
        Write the system's figures; show a progress bar.
    fmi : {"2.0", "3.0"}
        Run the project's components as their FMI 2.0 or FMI 3.0 builds (``--fmi``).

    Returns
    -------
    RunResult
        Recorded signals (full precision, equal to ``results.csv``), units, metrics, status.
    """
    return run_study(system, out_dir=Path(out) if out is not None else None, workspace=workspace,
                     stop=stop, step=step, algorithm=algorithm, sets=dict(set or {}), plot=plot,
                     progress=progress, scenario=Path(scenario) if scenario else None, fmi=fmi)


def _read_json(path: Path) -> dict[str, Any] | None:
    try:
        return json.loads(read_limited(path, 64 << 20))
    except (OrchestratorError, ValueError):
        return None


def _same_experiment(a: dict[str, Any] | None, b: dict[str, Any]) -> bool:
    if not a or a.get("status") != "ok":
        return False
    keys = ("step_size", "stop_time", "algorithm")
    return all(a.get(k) == b.get(k) for k in keys) and a.get("versions") == b.get("versions")


def pack_systems(build_dir: Path, names: list[str] | None = None) -> list[Path]:
    """Write ``build/systems/<scenario>.ssp`` for every scenario (with its designed gains)."""
    from fuzzycosim.orchestrator.ssp import write_ssp

    out = []
    for name in names or available_systems():
        system = load_system(name)
        path = build_dir / "systems" / f"{safe_name(system.name)}.ssp"
        write_ssp(bind(system, build_dir / "fmus"), path, _designed(system, build_dir))
        out.append(path)
    return out


def _designed(system: SystemStructure, build_dir: Path) -> dict[str, dict[str, float]]:
    """The designed gains of a system with a design, ``{component: {parameter: value}}``."""
    if not system.study.design:
        return {}
    rec = ensure_design(system, build_dir)
    return {rec["component"]: dict(rec["parameters"])}


def export_loop(name: str | Path | SystemStructure, build_dir: Path, out_dir: Path,
                patterns: list[str] | None = None) -> Path:
    """Export a system as one co-simulation FMU (``fmus.common.system_loop``); return its path.

    ``name`` is what :func:`~fuzzycosim.orchestrator.loader.load_system` takes (a bundled
    system's name, a YAML file, an ``.ssd`` or an ``.ssp``) or a loaded system: the FMU
    carries that system as it is written (its components, FMUs and parameters; designed
    gains for a system with a design), packed beside the generated source.
    """
    import importlib.util

    from fuzzycosim.fmus.builder import FmuSource, build_fmu
    from fuzzycosim.orchestrator.observer import select_variables
    from fuzzycosim.orchestrator.ssp import write_ssp

    system = name if isinstance(name, SystemStructure) else load_system(name)
    if not system.step_size > 0:
        raise AppError(f"system {system.name} names no base step; the exported loop steps at it (add one to the file)")
    ensure_built(build_dir / "fmus")
    model = "".join(w.capitalize() for w in re.split(r"[^A-Za-z0-9]+", system.name) if w) + "Loop"
    folder = re.sub(r"[^a-z0-9_]", "_", system.name.lower()) + "_loop"
    src_dir = make_folder(make_folder(build_dir / "export", "export folder") / folder, "export folder")
    bound = bind(system, build_dir / "fmus")
    ssp = write_ssp(bound, src_dir / "system.ssp", _designed(system, build_dir)).path
    packed = load_system(ssp)  # parameters as packed: designed gains included
    outputs: list[tuple[str, str, str]] = []
    parameters: list[tuple[str, str, str, str, float, bool]] = []
    available = []
    meta = {}
    for cname in system.components:
        img = bound.images[cname]
        values = packed.components[cname].parameters
        for v in img.variables.values():
            desc = f"{cname}: {(v.description or v.name)}".replace('"', "'")
            if v.causality == "output" and v.type == "Real":
                ref = f"{cname}.{v.name}"
                available.append(ref)
                meta[ref] = (v.unit or "1", (v.description or v.name).replace('"', "'"))
            elif v.causality == "parameter" and v.type in ("Real", "Integer"):
                start = values.get(v.name, v.start)
                value = float(start) if v.type == "Real" else int(float(start))
                parameters.append((f"{cname}.{v.name}", v.type, v.unit or "1", desc, value,
                                   v.variability == "tunable"))
    for ref in select_variables(available, patterns or system.study.record):
        outputs.append((ref, *meta[ref]))
    write_atomic(src_dir / "__init__.py", "")  # links planted in the folder are replaced, not followed
    desc = " ".join(f"Closed loop {system.name} as one FMU: {system.description}".split())
    write_atomic(
        src_dir / "model.py",
        '"""Generated by fuzzycosim export: the system as one co-simulation FMU."""\n\n'
        "from fuzzycosim.fmus.common.system_loop import SystemLoopSlave\n\n\n"
        f"class {model}Slave(SystemLoopSlave):\n"
        f"    fmu_name = {model!r}\n"
        f"    fmu_description = {desc!r}\n"
        f"    default_stop = {system.stop_time!r}\n"
        f"    default_step = {system.step_size!r}\n"
        f"    BASE_STEP = {system.step_size!r}\n"
        f"    SYSTEM_SSP = 'system.ssp'\n"
        f"    RESOURCE_FILES = {{'system.ssp': {str(ssp)!r}}}\n"
        f"    OUTPUTS = {tuple(outputs)!r}\n"
        f"    PARAMETERS = {tuple(parameters)!r}\n"
    )
    spec = importlib.util.spec_from_file_location(f"_fcs_export_{folder}", src_dir / "model.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    cls = getattr(module, f"{model}Slave")
    make_folder(out_dir, "output folder")
    return build_fmu(FmuSource(folder, cls, src_dir), out_dir, force=True).path


