"""Command-line front door: ``fuzzycosim build | design | run | sweep | list`` and more.

``build`` and ``design`` dispatch to the FMU builder (``fmus.builder``) and to the
scenarios' design recipes (``systems.designs``), imported on demand; the master
itself (``orchestrator.execution``) only talks FMI. Every expected failure ends in a
one-line message on stderr and a non-zero exit status, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import platform
import sys
import time
from importlib import metadata
from pathlib import Path
from typing import Any

from .errors import ConfigurationError, FMUError, OrchestratorError, SystemStructureError
from .execution import Execution
from .metrics import compute_metrics
from .observer import ProgressObserver, Recorder
from .plots import plot_run, read_results_csv
from .structure import MetricSpec, SystemStructure, available_systems, evaluate_number, load_system

__all__ = ["main", "run_system", "ensure_built", "ensure_design", "design_overrides", "versions"]

logger = logging.getLogger("fuzzycosim")

ROOT = Path(__file__).resolve().parent.parent


class CliError(OrchestratorError):
    """A command cannot be carried out; the message is shown as is."""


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


def ensure_built(fmu_dir: Path, force: bool = False, runtime: str = "fuzzycosim") -> list[Any]:
    """Build (incrementally) every FMU into ``fmu_dir``; raise CliError on failure."""
    from fmus.builder import BuildError, build_all

    try:
        return build_all(fmu_dir, force=force, runtime=runtime)
    except BuildError as exc:
        raise CliError(f"build failed: {exc}") from None


def design_overrides(record: dict[str, Any]) -> dict[str, float]:
    """A design record's gains as parameter overrides ``{component.parameter: value}``."""
    return {f"{record['component']}.{k}": v for k, v in record["parameters"].items()}


def ensure_design(system: SystemStructure, build_dir: Path, force: bool = False) -> dict[str, Any]:
    """Run or reuse the system's gain design; return its record (parameters, report)."""
    from controllers import ControllerError
    from systems.designs import design_system

    assert system.design is not None
    spec = dict(system.design)
    for key in ("recipe", "component"):
        if key not in spec:
            raise CliError(f"system {system.name}: design needs {key!r}")
    comp = spec["component"]
    if comp not in system.components:
        raise CliError(f"system {system.name}: design component {comp!r} does not exist")
    plant = spec.get("plant")
    plant_params = dict(system.components[plant].parameters) if plant in system.components else {}
    for k, v in list(spec.items()):
        if isinstance(v, str) and k not in ("recipe", "component", "plant"):
            spec[k] = evaluate_number(v, f"system {system.name}: design {k}")
    try:
        return design_system(system.name, spec, plant_params, build_dir, force=force)
    except KeyError as exc:
        raise CliError(f"system {system.name}: {exc.args[0]}") from None
    except ControllerError as exc:
        raise CliError(f"design of {system.name} failed: {exc}") from None


def _parse_sets(items: list[str]) -> dict[str, float]:
    out = {}
    for item in items:
        key, eq, val = item.partition("=")
        if not eq or "." not in key:
            raise CliError(f"--set {item!r}: expected INSTANCE.VARIABLE=VALUE")
        value = evaluate_number(val, f"--set {key}")
        if math.isnan(value):
            raise CliError(f"--set {key}: value is NaN")
        out[key.strip()] = value
    return out


def run_system(
    name: str,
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
) -> dict[str, Any]:
    """Build if needed, design if needed, run a system, write results; return ``run.json``.

    ``record_decimation`` replaces the system's (record every n-th base step);
    ``metrics`` are added to the system's declared metrics (same name: replaced).
    ``build=False`` uses the FMUs and designs as they are (sweep workers: the driver
    builds once; a long-lived worker must not rebuild from modules it imported earlier).

    Raises
    ------
    OrchestratorError
        Any failure; the partial ``results.csv`` and a ``run.json`` with
        ``status: failed`` are kept in ``out_dir``.
    """
    system = load_system(name)
    build_dir = build_dir or ROOT / "build"
    fmu_dir = build_dir / "fmus"
    out_dir = out_dir or ROOT / "runs" / system.name
    if build:
        ensure_built(fmu_dir)
    overrides: dict[str, float] = {}
    design_record = None
    if system.design:
        design_record = ensure_design(system, build_dir)
        overrides.update(design_overrides(design_record))
    overrides.update(sets or {})
    execution = Execution(
        system, fmu_dir, step_size=step, stop_time=stop, algorithm=algorithm,
        parameter_overrides=overrides, init_tolerance=init_tolerance,
    )
    out_dir.mkdir(parents=True, exist_ok=True)
    recorder = Recorder(system.record, record_decimation or system.record_decimation, out_dir / "results.csv")
    metric_specs = {m.name: m for m in system.metrics}
    metric_specs.update({m.name: m for m in metrics or []})
    execution.add_observer(recorder)
    scenario_info = None
    if scenario is not None:
        from .scenario import ScenarioRunner, load_scenario

        sc = load_scenario(Path(scenario))
        execution.add_manipulator(ScenarioRunner(sc))
        scenario_info = sc.to_dict()
    pacer = None
    if realtime is not None:
        from .observer import RealTimePacer

        pacer = RealTimePacer(realtime)
        execution.add_observer(pacer)
    execution.add_observer(ProgressObserver(system.name, enabled=progress))
    info: dict[str, Any] = {
        "system": system.name,
        "description": system.description,
        "source": str(system.source) if system.source else None,
        "structure": system.to_dict(),
        "versions": versions(),
        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "design": design_record,
        "scenario": scenario_info,
    }
    t0 = time.perf_counter()
    error: BaseException | None = None
    try:
        execution.run()
    except (OrchestratorError, KeyboardInterrupt) as exc:
        error = exc
    wall = time.perf_counter() - t0
    info.update(execution.metadata())
    info["wall_time_s"] = wall
    info["simulated_time_s"] = execution.time
    info["real_time_factor"] = execution.time / wall if wall > 0 else None
    info["steps"] = execution.step_index
    if pacer is not None:
        info["realtime_target"] = realtime
        info["realtime_achieved"] = pacer.achieved
    info["results"] = "results.csv"
    if error is None:
        info["status"] = "ok"
        info["metrics"] = compute_metrics(list(metric_specs.values()), recorder.as_dict())
    else:
        info["status"] = "interrupted" if isinstance(error, KeyboardInterrupt) else "failed"
        info["error"] = str(error) or type(error).__name__
        if isinstance(error, FMUError):
            info["fmu_log"] = error.log[-20:]
        info["metrics"] = {}
    (out_dir / "run.json").write_text(json.dumps(info, indent=2, default=str) + "\n")
    if error is not None:
        if isinstance(error, KeyboardInterrupt):
            raise CliError(
                f"interrupted at t = {execution.time:g} s; partial results in {out_dir}"
            ) from None
        raise error
    if plot:
        compare = {}
        for spec in system.plots:
            other = spec.compare_with
            if other and other not in compare:
                other_dir = out_dir.parent / other
                other_info = _read_json(other_dir / "run.json")
                if not _same_experiment(other_info, info):
                    logger.info("running %s for the comparison plot", other)
                    run_system(other, out_dir=other_dir, stop=stop, step=step,
                               algorithm=algorithm, progress=progress, build_dir=build_dir,
                               scenario=scenario)
                compare[other] = read_results_csv(other_dir / "results.csv")
        info["plots"] = [p.name for p in plot_run(system.plots, recorder.as_dict(), out_dir,
                                                   system.name, compare)]
        (out_dir / "run.json").write_text(json.dumps(info, indent=2, default=str) + "\n")
    return info


def _read_json(path: Path) -> dict[str, Any] | None:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def _same_experiment(a: dict[str, Any] | None, b: dict[str, Any]) -> bool:
    if not a or a.get("status") != "ok":
        return False
    keys = ("step_size", "stop_time", "algorithm")
    return all(a.get(k) == b.get(k) for k in keys) and a.get("versions") == b.get("versions")


# ---------------------------------------------------------------------- commands
def pack_systems(build_dir: Path, names: list[str] | None = None) -> list[Path]:
    """Write ``build/systems/<scenario>.ssp`` for every scenario (with its designed gains)."""
    from .ssp import write_ssp

    fmu_dir = build_dir / "fmus"
    fmu_paths = {p.stem: p for p in fmu_dir.glob("*.fmu")}
    out = []
    for name in names or available_systems():
        system = load_system(name)
        extra: dict[str, dict[str, float]] = {}
        if system.design:
            rec = ensure_design(system, build_dir)
            extra[rec["component"]] = dict(rec["parameters"])
        path = build_dir / "systems" / f"{system.name}.ssp"
        write_ssp(system, fmu_paths, path, extra)
        out.append(path)
    return out


def _cmd_build(args: argparse.Namespace) -> int:
    from fmpy.validation import validate_fmu

    out = Path(args.out)
    results = ensure_built(out / "fmus", force=args.force, runtime=args.runtime)
    bad = 0
    for r in results:
        problems = validate_fmu(str(r.path))
        bad += bool(problems)
        state = "built" if r.rebuilt else "up to date"
        print(f"{r.name:24s} {state:11s} {r.path}  validation: "
              f"{'no message' if not problems else '; '.join(problems)}")
    if bad:
        raise CliError(f"{bad} FMU(s) failed fmpy validation")
    for p in pack_systems(out):
        print(f"{p.stem:24s} packed      {p}  (SSP 1.0, schema-checked)")
    return 0


def _cmd_design(args: argparse.Namespace) -> int:
    system = load_system(args.system)
    if not system.design:
        raise CliError(f"system {system.name} declares no design")
    rec = ensure_design(system, Path(args.build_dir), force=args.force)
    print(json.dumps({"component": rec["component"], "parameters": rec["parameters"],
                      "report": rec["report"]}, indent=2))
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    for what, v in (("--stop", args.stop), ("--step", args.step), ("--realtime", args.realtime)):
        if v is not None and not (v > 0 and math.isfinite(v)):
            raise ConfigurationError(f"{what} must be a finite number > 0, got {v!r}")
    info = run_system(
        args.system,
        out_dir=Path(args.out) if args.out else None,
        stop=args.stop,
        step=args.step,
        algorithm=args.algorithm,
        plot=args.plot,
        sets=_parse_sets(args.set or []),
        progress=not args.no_progress,
        build_dir=Path(args.build_dir),
        scenario=Path(args.scenario) if args.scenario else None,
        realtime=args.realtime,
        init_tolerance=args.init_tolerance,
    )
    out = Path(args.out) if args.out else ROOT / "runs" / info["system"]
    print(f"{info['system']}: {info['steps']} steps of {info['step_size']:g} s "
          f"({info['algorithm']}), wall time {info['wall_time_s']:.2f} s, "
          f"real-time factor {info['real_time_factor']:.2f}"
          + (f" (target {args.realtime:g})" if args.realtime else ""))
    for k, m in info["metrics"].items():
        shown = f"{m['value']:.6g} {m['unit']}" if m["value"] is not None else f"n/a ({m['note']})"
        print(f"  {k:24s} {shown}")
    print(f"  results: {out / 'results.csv'}")
    for p in info.get("plots", []):
        print(f"  plot: {out / p}")
    return 0


def _cmd_plan(args: argparse.Namespace) -> int:
    from .plan import explain_schedule

    system = load_system(args.system)
    build_dir = Path(args.build_dir)
    ensure_built(build_dir / "fmus")
    print(explain_schedule(system, build_dir / "fmus", algorithm=args.algorithm,
                           step_size=args.step, stop_time=args.stop))
    return 0


def export_loop(name: str, build_dir: Path, out_dir: Path, patterns: list[str] | None = None) -> Path:
    """Export a scenario as one co-simulation FMU (``fmus.common.system_loop``); return its path."""
    import importlib.util
    import re

    from fmus.builder import FmuSource, build_fmu

    from .fmu import load_image
    from .observer import select_variables

    system = load_system(name)
    ensure_built(build_dir / "fmus")
    (ssp,) = pack_systems(build_dir, [system.name])
    packed = load_system(ssp)  # parameters as packed: designed gains included
    outputs: list[tuple[str, str, str]] = []
    parameters: list[tuple[str, str, str, str, float, bool]] = []
    available = []
    meta = {}
    for cname, comp in system.components.items():
        img = load_image(build_dir / "fmus" / f"{comp.fmu}.fmu")
        values = packed.components[cname].parameters
        for v in img.md.modelVariables:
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
    for ref in select_variables(available, patterns or system.record):
        outputs.append((ref, *meta[ref]))
    model = "".join(w.capitalize() for w in re.split(r"[^A-Za-z0-9]+", system.name) if w) + "Loop"
    folder = re.sub(r"[^a-z0-9_]", "_", system.name.lower()) + "_loop"
    src_dir = build_dir / "export" / folder
    src_dir.mkdir(parents=True, exist_ok=True)
    (src_dir / "__init__.py").write_text("")
    desc = " ".join(f"Closed loop {system.name} as one FMU: {system.description}".split())
    (src_dir / "model.py").write_text(
        '"""Generated by fuzzycosim export: the system as one co-simulation FMU."""\n\n'
        "from fmus.common.system_loop import SystemLoopSlave\n\n\n"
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
    return build_fmu(FmuSource(folder, cls, src_dir), out_dir, force=True).path


def _cmd_export(args: argparse.Namespace) -> int:
    from fmpy.validation import validate_fmu

    path = export_loop(args.system, Path(args.build_dir), Path(args.out), args.output or None)
    problems = validate_fmu(str(path))
    print(f"{path}  validation: {'no message' if not problems else '; '.join(problems)}")
    if problems:
        raise CliError("the exported FMU failed fmpy validation")
    return 0


def _cmd_crosscheck(args: argparse.Namespace) -> int:
    from .crosscheck import write_crosscheck

    build_dir = Path(args.build_dir)
    ensure_built(build_dir / "fmus")
    reports = write_crosscheck(build_dir / "fmus", Path(args.out))
    bad = 0
    for r in reports:
        bad += bool(r["problems"])
        print(f"{r['fmu']:22s} {r['dir']}  validate_test_fmu: "
              f"{'no problem' if not r['problems'] else '; '.join(r['problems'])}")
    if bad:
        raise CliError(f"{bad} cross-check folder(s) failed fmpy's validate_test_fmu")
    return 0


def _cmd_table(args: argparse.Namespace) -> int:
    from systems.tables import TABLES, format_table

    if args.paper not in TABLES:
        raise CliError(f"unknown table {args.paper!r}; available: {', '.join(sorted(TABLES))}")
    title, rows = TABLES[args.paper]
    print(title)
    print(format_table(rows()))
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from .sweep import SweepSpec, load_sweep_spec, parse_range, parse_seeds, run_sweep

    kw: dict[str, Any] = load_sweep_spec(Path(args.spec)) if args.spec else {}
    if args.system:
        kw["systems"] = tuple(args.system)
    if args.param:
        kw["params"] = tuple(kw.get("params", ())) + tuple(parse_range(p) for p in args.param)
    if args.seeds is not None:
        kw["seeds"] = parse_seeds(args.seeds)
    if args.seed_param:
        kw["seed_params"] = tuple(args.seed_param)
    for key in ("sample", "samples", "sample_seed", "stop"):
        if getattr(args, key) is not None:
            kw[key] = getattr(args, key)
    if args.set:
        kw["sets"] = {**kw.get("sets", {}), **_parse_sets(args.set)}
    if args.trajectories:
        kw["trajectories"] = True
    if args.decimate is not None:
        kw["record_decimation"] = args.decimate
    if args.metric:
        kw["plot_metrics"] = tuple(args.metric)
    if not kw.get("systems"):
        raise CliError("sweep: name at least one system (or give --spec with systems)")
    spec = SweepSpec(**kw)
    out = Path(args.out) if args.out else ROOT / "runs" / "sweeps" / "-".join(
        load_system(s).name for s in spec.systems)
    meta = run_sweep(spec, out, scheduler=args.scheduler, workers=args.workers,
                     build_dir=Path(args.build_dir), resume=args.resume, retry_failed=args.retry_failed,
                     progress=not args.no_progress)
    c = meta["cluster"]
    print(f"sweep {meta['digest']}: {meta['rows']} runs ({meta['ok']} ok, {meta['failed']} failed), "
          f"wall time {meta['wall_time_s']:.1f} s"
          + (f", {c['workers']} worker(s) on {c['kind']} cluster {c['scheduler']}" if c else ""))
    for system, metrics in meta.get("summary", {}).items():
        print(f"  {system}")
        for name, st in metrics.items():
            print(f"    {name:28s} median {st['median']:.4g}  mean {st['mean']:.4g}  std {st['std']:.3g}  "
                  f"[{st['min']:.4g}, {st['max']:.4g}]  n={st['n']}")
    print(f"  table: {out / 'results.parquet'} (and results.csv); metadata: {out / 'sweep.json'}"
          + (f"; plot: {out / meta['summary_plot']}" if meta.get("summary_plot") else ""))
    return 1 if meta["failed"] else 0


def _cmd_list(args: argparse.Namespace) -> int:
    for name in available_systems():
        s = load_system(name)
        print(f"{name:20s} {s.description.strip().splitlines()[0] if s.description else ''}")
    return 0


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="fuzzycosim", description=__doc__.splitlines()[0])
    p.add_argument("-v", "--verbose", action="store_true", help="log at INFO level")
    sub = p.add_subparsers(dest="command", required=True)
    b = sub.add_parser("build", help="build every FMU under fmus/ into build/fmus")
    b.add_argument("--out", default=str(ROOT / "build"),
                   help="build folder (FMUs in OUT/fmus, systems in OUT/systems)")
    b.add_argument("--force", action="store_true", help="rebuild even if up to date")
    b.add_argument("--runtime", choices=("fuzzycosim", "pythonfmu"), default="fuzzycosim",
                   help="FMU binaries: the project's C runtime, compiled with the system C compiler "
                        "(default), or pythonfmu 0.7's prebuilt wrapper (fallback; needs libpython "
                        "preloaded in non-Python hosts)")
    b.set_defaults(func=_cmd_build)
    d = sub.add_parser("design", help="LMI gain design of a system's controller")
    d.add_argument("system")
    d.add_argument("--force", action="store_true")
    d.add_argument("--build-dir", default=str(ROOT / "build"))
    d.set_defaults(func=_cmd_design)
    r = sub.add_parser("run", help="run a system (scenario name or YAML path)")
    r.add_argument("system")
    r.add_argument("--stop", type=float, help="stop time, s")
    r.add_argument("--step", type=float, help="base step, s")
    r.add_argument("--algorithm", choices=["gauss-seidel", "jacobi"])
    r.add_argument("--out", help="output folder (default runs/<system>)")
    r.add_argument("--plot", action="store_true", help="write the scenario's PNG figures")
    r.add_argument("--set", action="append", metavar="INST.VAR=VALUE",
                   help="override a parameter (repeatable)")
    r.add_argument("--scenario", help="timed events (YAML/JSON, libcosim's scenario format)")
    r.add_argument("--realtime", type=float, metavar="FACTOR",
                   help="pace the run at FACTOR x real time (1 = wall clock)")
    r.add_argument("--init-tolerance", type=float, metavar="TOL",
                   help="solve algebraic loops at initialization by fixed-point iteration")
    r.add_argument("--no-progress", action="store_true")
    r.add_argument("--build-dir", default=str(ROOT / "build"))
    r.set_defaults(func=_cmd_run)
    pl = sub.add_parser("plan", help="explain the schedule: order, delays, decimation")
    pl.add_argument("system")
    pl.add_argument("--algorithm", choices=["gauss-seidel", "jacobi"])
    pl.add_argument("--step", type=float)
    pl.add_argument("--stop", type=float)
    pl.add_argument("--build-dir", default=str(ROOT / "build"))
    pl.set_defaults(func=_cmd_plan)
    ex = sub.add_parser("export", help="export a scenario as one co-simulation FMU (the whole loop)")
    ex.add_argument("system")
    ex.add_argument("--out", default=str(ROOT / "build" / "loops"), help="output folder")
    ex.add_argument("--output", action="append", metavar="GLOB",
                    help="outputs to expose (default: the scenario's recorded signals)")
    ex.add_argument("--build-dir", default=str(ROOT / "build"))
    ex.set_defaults(func=_cmd_export)
    cc = sub.add_parser("crosscheck", help="write FMI cross-check deliverables for every FMU")
    cc.add_argument("--out", default=str(ROOT / "build" / "cross-check"))
    cc.add_argument("--build-dir", default=str(ROOT / "build"))
    cc.set_defaults(func=_cmd_crosscheck)
    tb = sub.add_parser("table", help="print a paper's table computed from the implemented rule bases")
    tb.add_argument("paper", help="seed001 (or seed000)")
    tb.set_defaults(func=_cmd_table)
    sw = sub.add_parser("sweep", help="parameter sweep / Monte-Carlo study on Dask (local cluster by default)")
    sw.add_argument("system", nargs="*", help="scenario names or YAML paths (each gets the same points)")
    sw.add_argument("--spec", help="sweep specification file (YAML); options below add to or replace it")
    sw.add_argument("--param", action="append", metavar="INST.VAR=LOW:HIGH[:N]",
                    help="swept parameter; LOW/HIGH may be percentages of the nominal value (-15%%:15%%)")
    sw.add_argument("--seeds", metavar="A..B", help="replications: seeds A to B (inclusive)")
    sw.add_argument("--seed-param", action="append", metavar="INST.VAR",
                    help="parameter that receives the seed (default: every parameter named seed)")
    sw.add_argument("--sample", choices=["grid", "random", "lhs"], help="how points are drawn (default grid)")
    sw.add_argument("--samples", type=int, help="number of points for random / lhs")
    sw.add_argument("--sample-seed", type=int, help="seed of the random / lhs sampler (default 0)")
    sw.add_argument("--stop", type=float, help="stop time of every run, s")
    sw.add_argument("--set", action="append", metavar="INST.VAR=VALUE", help="fixed override for every run")
    sw.add_argument("--trajectories", action="store_true", help="keep each run's results.csv under OUT/runs/")
    sw.add_argument("--decimate", type=int, metavar="N", help="record every N-th base step")
    sw.add_argument("--metric", action="append", help="metric(s) of the summary plot (default: first four)")
    sw.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="submit to a running Dask scheduler")
    sw.add_argument("--workers", type=int, help="local cluster size (default: one per core)")
    sw.add_argument("--out", help="output folder (default runs/sweeps/<systems>)")
    sw.add_argument("--resume", action="store_true", help="finish an interrupted sweep in OUT")
    sw.add_argument("--retry-failed", action="store_true", help="with --resume: run the failed rows again")
    sw.add_argument("--no-progress", action="store_true")
    sw.add_argument("--build-dir", default=str(ROOT / "build"))
    sw.set_defaults(func=_cmd_sweep)
    ls = sub.add_parser("list", help="list the scenarios")
    ls.set_defaults(func=_cmd_list)
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``fuzzycosim`` command."""
    args = _parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    try:
        return int(args.func(args))
    except (OrchestratorError, SystemStructureError, ConfigurationError) as exc:
        print(f"fuzzycosim: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("fuzzycosim: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into a reader that closed (| head)
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141


def console_main() -> None:
    """The ``fuzzycosim`` console script: :func:`main`, and its status as exit status.

    A process that loaded FMUs built on pythonfmu's wrapper cannot finalize normally;
    :func:`orchestrator.quirks.exit_process` ends it then (and only then).
    """
    from .quirks import exit_process

    status = main()
    exit_process(status)
    sys.exit(status)


if __name__ == "__main__":  # pragma: no cover
    console_main()
