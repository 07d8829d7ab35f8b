"""Command-line front door: ``fuzzycosim build | design | run | sweep | list`` and more.

This module only parses arguments and prints; what a command does is in the application
layer (:mod:`fuzzycosim.app`, :mod:`fuzzycosim.sweep`). Every expected failure ends in a
one-line message on stderr and a non-zero exit status, never a traceback.
"""

from __future__ import annotations

import argparse
import errno
import json
import logging
import math
import re
import sys
import time
from pathlib import Path
from typing import Any

from fuzzycosim import __version__
from fuzzycosim.app import (
    DEFAULT_MAX_STEPS,
    AppError,
    RunInterrupted,
    Workspace,
    ensure_built,
    ensure_design,
    export_loop,
    pack_systems,
    run_system,
    safe_name,
    warm_kernels,
)
from fuzzycosim.orchestrator.errors import ConfigurationError, OrchestratorError, SystemStructureError
from fuzzycosim.orchestrator.loader import (
    available_systems,
    bundled_files,
    did_you_mean,
    load_system,
    resolve_bundled,
)
from fuzzycosim.orchestrator.scratch import exit_status, install_signal_cleanup, terminated
from fuzzycosim.orchestrator.structure import evaluate_number

__all__ = ["CliError", "console_main", "fmi_versions", "main"]

logger = logging.getLogger("fuzzycosim")


class CliError(AppError):
    """Arguments that cannot be carried out; the message is shown as is."""


# ---------------------------------------------------------------------- commands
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


def fmi_versions(text: str) -> list[str]:
    """The FMI versions of ``build --fmi``: ``2``, ``3``, ``2,3`` or ``both`` (``2.0``/``3.0`` also)."""
    items = ["2", "3"] if text.strip().lower() == "both" else [t.strip() for t in text.split(",") if t.strip()]
    versions = []
    for item in items:
        version = {"2": "2.0", "2.0": "2.0", "3": "3.0", "3.0": "3.0"}.get(item)
        if version is None:
            raise argparse.ArgumentTypeError(f"unknown FMI version {item!r} (choose 2, 3, 2,3 or both)")
        if version not in versions:
            versions.append(version)
    if not versions:
        raise argparse.ArgumentTypeError("no FMI version given (choose 2, 3, 2,3 or both)")
    return versions


def _cmd_build(args: argparse.Namespace) -> int:
    from fmpy.validation import validate_fmu

    from fuzzycosim.fmus.builder import FMI3_SUBDIR, BuildError, build_all

    out = Path(args.build_dir)
    bad = 0

    def report(r: Any) -> None:  # as each FMU is built, not all at the end
        nonlocal bad
        problems = validate_fmu(str(r.path))
        bad += bool(problems)
        state = "built" if r.rebuilt else "up to date"
        print(f"{r.name:24s} {state:11s} {r.path}  validation: "
              f"{'no message' if not problems else '; '.join(problems)}", flush=True)

    if "3.0" in args.fmi and args.runtime != "fuzzycosim":
        raise CliError("--fmi 3 needs --runtime fuzzycosim (pythonfmu's wrapper is FMI 2.0 only)")
    if "2.0" in args.fmi:
        ensure_built(out / "fmus", force=args.force, runtime=args.runtime, on_result=report)
    if "3.0" in args.fmi:
        try:
            build_all(out / "fmus" / FMI3_SUBDIR, force=args.force, fmi_version="3.0", on_result=report)
        except BuildError as exc:
            raise CliError(f"build failed: {exc}") from None
    if bad:
        raise CliError(f"{bad} FMU(s) failed fmpy validation")
    for p in pack_systems(out) if "2.0" in args.fmi else []:
        print(f"{p.stem:24s} packed      {p}  (SSP 1.0, schema-checked)")
    if args.warm:
        from fuzzycosim.controllers import jit

        t0 = time.perf_counter()
        times = warm_kernels(out / "fmus")
        ok = sum(t == t for t in times.values())
        print(f"kernels warmed for {ok} of {len(times)} systems in {time.perf_counter() - t0:.1f} s; {jit.status()}")
    return 0


def _cmd_design(args: argparse.Namespace) -> int:
    system = load_system(args.system)
    if not system.study.design:
        raise CliError(f"system {system.name} declares no design")
    rec = ensure_design(system, Path(args.build_dir), force=args.force)
    from fuzzycosim.systems.designs import design_path  # as ensure_design: the recipes load on use

    path = design_path(system.name, Path(args.build_dir))
    gains = ", ".join(f"{k} = {v:.4g}" for k, v in list(rec["parameters"].items())[:4])
    more = len(rec["parameters"]) - 4
    print(f"{system.name}: {rec['component']} gains {gains}" + (f" (+{more} more)" if more > 0 else "")
          + f"; record {path}")
    if args.json:
        print(json.dumps({"component": rec["component"], "parameters": rec["parameters"],
                          "report": rec["report"]}, indent=2))
    return 0


def _max_steps(text: str) -> int:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (math.isfinite(value) and value >= 0 and value == int(value)):
        raise argparse.ArgumentTypeError(f"must be a whole number >= 0, got {text!r}")
    return int(value)


def _cmd_run(args: argparse.Namespace) -> int:
    for what, v, hi in (("--stop", args.stop, 9e9), ("--step", args.step, 9e9), ("--realtime", args.realtime, 1e6),
                        ("--init-tolerance", args.init_tolerance, 1.0)):
        if v is not None and not (v > 0 and math.isfinite(v)):
            raise ConfigurationError(f"{what} must be a finite number > 0, got {v!r}")
        if v is not None and v > hi:  # e.g. --stop 1e300 s: integer-nanosecond time cannot hold it
            raise ConfigurationError(f"{what} {v:g} is above the largest accepted value {hi:g}")
    if args.realtime is not None and args.realtime < 1e-6:
        raise ConfigurationError(f"--realtime {args.realtime:g} is below the smallest accepted factor 1e-06")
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
        scenario=resolve_bundled(args.scenario, "scenario") if args.scenario else None,
        realtime=args.realtime,
        init_tolerance=args.init_tolerance,
        max_steps=args.max_steps or None,
        workspace=args.ws.root,
        fmi=f"{args.fmi}.0",
    )
    out = Path(args.out) if args.out else args.ws.runs / safe_name(info["system"])
    print(f"{info['system']}: {info['steps']} steps of {info['step_size']:g} s "
          f"({info['algorithm']}), wall time {info['wall_time_s']:.2f} s, "
          f"real-time factor {info['real_time_factor']:.2f}"
          + (f" (target {args.realtime:g})" if args.realtime else ""))
    if info.get("terminated_by"):
        print(f"  ended at t = {info['terminated_by']['time']:.9g} s: {info['terminated_by']['instance']} "
              "asked to end the simulation")
    for k, m in info["metrics"].items():
        unit = "" if m["unit"] in ("", "1") else f" {m['unit']}"  # no bare "1" for dimensionless values
        shown = f"{m['value']:.6g}{unit}" if m["value"] is not None else f"n/a ({m['note']})"
        print(f"  {k:24s} {shown}")
    print(f"  results: {out / 'results.csv'}")
    for p in info.get("plots", []):
        print(f"  plot: {out / p}")
    return 0


def _cmd_plan(args: argparse.Namespace) -> int:
    from fuzzycosim.orchestrator.plan import explain_schedule

    system = load_system(args.system)
    build_dir = Path(args.build_dir)
    ensure_built(build_dir / "fmus")
    print(explain_schedule(system, build_dir / "fmus", algorithm=args.algorithm,
                           step_size=args.step, stop_time=args.stop,
                           break_loops=args.init_tolerance is not None))
    return 0


def _cmd_export(args: argparse.Namespace) -> int:
    from fmpy.validation import validate_fmu

    path = export_loop(args.system, Path(args.build_dir), Path(args.out) if args.out else args.ws.build / "loops",
                       args.expose or None)
    problems = validate_fmu(str(path))
    print(f"{path}  validation: {'no message' if not problems else '; '.join(problems)}")
    if problems:
        raise CliError("the exported FMU failed fmpy validation")
    return 0


def _cmd_crosscheck(args: argparse.Namespace) -> int:
    from fuzzycosim.orchestrator.crosscheck import write_crosscheck

    build_dir = Path(args.build_dir)
    reports = []
    for version in args.fmi:
        fmu_dir = build_dir / "fmus" if version == "2.0" else build_dir / "fmus" / "3.0"
        ensure_built(fmu_dir, fmi_version=version)
        reports += write_crosscheck(fmu_dir, Path(args.out) if args.out else args.ws.build / "cross-check", version)
    bad = 0
    for r in reports:
        bad += bool(r["problems"])
        print(f"{r['fmu']:22s} {r['dir']}  validate_test_fmu: "
              f"{'no problem' if not r['problems'] else '; '.join(r['problems'])}")
    if bad:
        raise CliError(f"{bad} cross-check folder(s) failed fmpy's validate_test_fmu")
    return 0


def _cmd_table(args: argparse.Namespace) -> int:
    from fuzzycosim.systems.tables import TABLES, format_table

    if args.paper not in TABLES:
        raise CliError(f"unknown table {args.paper!r}; available: {', '.join(sorted(TABLES))}")
    title, rows = TABLES[args.paper]
    print(title)
    print(format_table(rows()))
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from fuzzycosim.sweep import SweepSpec, load_sweep_spec, parse_range, parse_seeds, run_sweep

    if args.max_runs < 1:
        raise CliError(f"--max-runs {args.max_runs}: must be at least 1")
    systems = list(args.system)
    spec_name = args.spec
    if spec_name is None and len(systems) == 1 and systems[0] not in available_systems() \
            and systems[0] in bundled_files("sweep"):  # sweep arm-robustness: a bundled specification
        spec_name, systems = systems[0], []
    kw: dict[str, Any] = (load_sweep_spec(resolve_bundled(spec_name, "sweep"), args.max_runs)
                          if spec_name else {})
    if systems:
        kw["systems"] = tuple(systems)
    if args.param:
        kw["params"] = tuple(kw.get("params", ())) + tuple(parse_range(p) for p in args.param)
    if args.seeds is not None:
        kw["seeds"] = parse_seeds(args.seeds, args.max_runs)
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
        raise CliError("sweep: name at least one system or a sweep specification (bundled: "
                       f"{', '.join(bundled_files('sweep'))})")
    if args.scheduler and not re.fullmatch(r"(tcp|tls|inproc|ucx|ws|wss)://[^\s/]+(:\d+)?/?", args.scheduler):
        raise CliError(f"--scheduler {args.scheduler!r}: expected an address like tcp://HOST:PORT")
    spec = SweepSpec(**kw)
    out = Path(args.out) if args.out else args.ws.runs / "sweeps" / safe_name("-".join(
        load_system(s).name for s in spec.systems))
    meta = run_sweep(spec, out, scheduler=args.scheduler, workers=args.workers,
                     build_dir=Path(args.build_dir), resume=args.resume, retry_failed=args.retry_failed,
                     progress=not args.no_progress, max_runs=args.max_runs)
    c = meta["cluster"]
    print(f"sweep {meta['digest']}: {meta['rows']} runs ({meta['ok']} ok, {meta['failed']} failed), "
          f"wall time {meta['wall_time_s']:.1f} s"
          + (f", {c['workers']} worker(s) on {c['kind']} cluster {c['scheduler']}" if c else ""))
    for system, metrics in meta.get("summary", {}).items():
        print(f"  {system}")
        for name, st in metrics.items():
            if "note" in st:
                print(f"    {name:28s} {st['note']}")
                continue
            print(f"    {name:28s} median {st['median']:.4g}  mean {st['mean']:.4g}  std {st['std']:.3g}  "
                  f"[{st['min']:.4g}, {st['max']:.4g}]  n={st['n']}")
    print(f"  table: {out / 'results.parquet'} (and results.csv); metadata: {out / 'sweep.json'}"
          + (f"; plot: {out / meta['summary_plot']}" if meta.get("summary_plot") else ""))
    return 1 if meta["failed"] else 0


def _cmd_list(args: argparse.Namespace) -> int:
    if args.files:
        print("Bundled files; print one with 'fuzzycosim show NAME', or copy one as a template:\n"
              "  fuzzycosim show pendulum-ffb > my-system.yaml   (then: fuzzycosim run my-system.yaml)")
        usage = {"system": "run NAME, extends: NAME", "base": "extends: NAME",
                 "scenario": "run SYSTEM --scenario NAME", "sweep": "sweep NAME"}
        for kind in ("system", "base", "scenario", "sweep"):
            files = bundled_files(kind)
            print(f"\n{kind}s ({usage[kind]}):")
            for name, path in files.items():
                print(f"  {name:26s} {path}")
        return 0
    for name in available_systems():
        system = load_system(name)
        text = " ".join(system.description.split())
        comps = ", ".join(f"{c} ({Path(str(spec.fmu)).stem})" for c, spec in system.components.items())
        print(f"{name}\n    {text}\n    components: {comps}\n    file: {system.source}")
    return 0


def _cmd_show(args: argparse.Namespace) -> int:
    for kind in ("system", "scenario", "sweep", "base"):
        path = bundled_files(kind).get(args.name)
        if path is not None:
            sys.stdout.write(path.read_text(encoding="utf-8"))
            return 0
    names = [n for kind in ("system", "scenario", "sweep", "base") for n in bundled_files(kind)]
    raise CliError(f"no bundled file named {args.name!r}{did_you_mean(args.name, names)}; "
                   "'fuzzycosim list --files' lists them")


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="fuzzycosim", description=__doc__.splitlines()[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog="examples:\n  fuzzycosim run pendulum-ffb --plot\n  fuzzycosim list\n"
                                       "  fuzzycosim sweep pendulum-ffb --param plant.m=-15%:15%:5\n"
                                       "  fuzzycosim show pendulum-ffb > my-system.yaml\n"
                                       "run 'fuzzycosim COMMAND --help' for a command's options")
    def global_options(parser: argparse.ArgumentParser, default: Any) -> None:
        # also accepted after the command (run pendulum-ffb -v): there they default to
        # SUPPRESS, so that an option given before the command is not reset
        parser.add_argument("-v", "--verbose", action="store_true", default=default or False,
                            help="log at INFO level")
        parser.add_argument("--debug", action="store_true", default=default or False,
                            help="show the Python traceback of an error (and log at DEBUG level)")
        parser.add_argument("--workspace", metavar="DIR", default=default,
                            help="folder of build/ and runs/ (default: the current folder)")

    global_options(p, None)
    p.add_argument("--version", action="version", version=f"fuzzycosim {__version__}")
    common = argparse.ArgumentParser(add_help=False)
    global_options(common, argparse.SUPPRESS)
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def command(name: str, help_: str, examples: list[str]) -> argparse.ArgumentParser:
        return sub.add_parser(name, help=help_, description=help_, parents=[common],
                              formatter_class=argparse.RawDescriptionHelpFormatter,
                              epilog="examples:\n" + "\n".join(f"  fuzzycosim {e}" for e in examples))

    build_dir_help = "build folder with fmus/ and design/ (default: build/ of the workspace)"
    b = command("build", "build every FMU into build/fmus (incremental) and validate each with fmpy",
                ["build", "build --force", "build --fmi both", "build --runtime pythonfmu --build-dir /tmp/b"])
    b.add_argument("--build-dir", dest="build_dir", default=None,
                   help="build folder (FMUs in BUILD_DIR/fmus, systems in BUILD_DIR/systems; default: build/ of "
                        "the workspace)")
    b.add_argument("--out", dest="build_dir", help=argparse.SUPPRESS)  # the older spelling
    b.add_argument("--force", action="store_true", help="rebuild even if up to date")
    b.add_argument("--fmi", type=fmi_versions, default=["2.0"], metavar="VERSIONS",
                   help="FMI version(s) of the FMUs: 2 (default; BUILD_DIR/fmus), 3 (BUILD_DIR/fmus/3.0), 2,3 or "
                        "both; the "
                        "systems are packed (SSP) when FMI 2.0 is built")
    b.add_argument("--warm", action="store_true",
                   help="then compile the FMUs' model kernels into the per-user cache (a few steps of "
                        "every bundled system), so that no run pays the first compilation")
    b.add_argument("--runtime", choices=("fuzzycosim", "pythonfmu"), default="fuzzycosim",
                   help="FMU binaries: the project's C runtime, compiled with the system C compiler "
                        "(default), or pythonfmu 0.7's prebuilt wrapper (fallback; needs libpython "
                        "preloaded in non-Python hosts)")
    b.set_defaults(func=_cmd_build)
    d = command("design", "LMI gain design of a system's controller (recorded in build/design)",
                ["design pendulum-ffb", "design coop-robots --force --json"])
    d.add_argument("system", help="a bundled system's name or a YAML file")
    d.add_argument("--force", action="store_true", help="design again even if the record is up to date")
    d.add_argument("--json", action="store_true", help="also print the whole record (gains and report)")
    d.add_argument("--build-dir", default=None, help=build_dir_help)
    d.set_defaults(func=_cmd_design)
    r = command("run", "run a system: build and design when needed, co-simulate, write results and metrics",
                ["run pendulum-ffb --plot", "run car-fuzzy-ekf --stop 5 --set sensors.seed=3",
                 "run my-system.yaml --algorithm jacobi --out /tmp/run1",
                 "run pendulum-ffb --scenario pendulum-step-disturbance",
                 "run pendulum-ffb -v --workspace /tmp/ws"])
    r.add_argument("system", help="a bundled system's name, a YAML file, an .ssd or an .ssp")
    r.add_argument("--stop", type=float, help="stop time, s")
    r.add_argument("--step", type=float, help="base step, s")
    r.add_argument("--algorithm", choices=["gauss-seidel", "jacobi"], help="master algorithm (default: the system's)")
    r.add_argument("--out", help="output folder (default: runs/<system> of the workspace)")
    r.add_argument("--plot", action="store_true",
                   help="write the system's PNG figures (a figure comparing with another system runs that one too)")
    r.add_argument("--set", action="append", metavar="INST.VAR=VALUE",
                   help="start value of a parameter or of an unconnected input (repeatable)")
    r.add_argument("--scenario", metavar="NAME_OR_FILE",
                   help="timed events (libcosim's scenario format): a bundled scenario's name "
                        f"({', '.join(bundled_files('scenario'))}) or a YAML/JSON file")
    r.add_argument("--realtime", type=float, metavar="FACTOR",
                   help="pace the run at FACTOR x real time (1 = wall clock)")
    r.add_argument("--init-tolerance", type=float, metavar="TOL",
                   help="solve algebraic loops at initialization by fixed-point iteration")
    r.add_argument("--max-steps", type=_max_steps, default=DEFAULT_MAX_STEPS, metavar="N",
                   help=f"refuse runs of more than N base steps (default {DEFAULT_MAX_STEPS:.0e}; 0: no limit)")
    r.add_argument("--fmi", choices=["2", "3"], default="2",
                   help="run the project's components as their FMI 2.0 (default) or FMI 3.0 builds")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.add_argument("--in-process", action="store_true",
                   help="simulate in this process (default: a child process, so that an FMU that crashes "
                        "the process leaves run.json saying crashed, with its signal and last log lines)")
    r.add_argument("--build-dir", default=None, help=build_dir_help)
    r.set_defaults(func=_cmd_run)
    pl = command("plan", "explain the schedule: stepping order, per-connection delay, decimation",
                 ["plan pendulum-ffb", "plan car-fuzzy-ekf --algorithm jacobi"])
    pl.add_argument("system", help="a bundled system's name, a YAML file, an .ssd or an .ssp")
    pl.add_argument("--algorithm", choices=["gauss-seidel", "jacobi"], help="master algorithm")
    pl.add_argument("--step", type=float, help="base step, s")
    pl.add_argument("--stop", type=float, help="stop time, s")
    pl.add_argument("--init-tolerance", type=float, metavar="TOL",
                    help="as for run: an algebraic loop is solved at initialization and broken in the schedule")
    pl.add_argument("--build-dir", default=None, help=build_dir_help)
    pl.set_defaults(func=_cmd_plan)
    ex = command("export", "export a system as one co-simulation FMU (the whole loop)",
                 ["export pendulum-ffb", "export pendulum-ffb --expose 'plant.*' --expose controller.u[1]",
                  "export pendulum-ffb --out /tmp/loops"])
    ex.add_argument("system", help="a bundled system's name or a YAML file")
    ex.add_argument("--out", default=None, metavar="DIR",
                    help="folder the FMU is written into (default: build/loops of the workspace)")
    ex.add_argument("--expose", dest="expose", action="append", metavar="GLOB",
                    help="component outputs the FMU exposes as its own outputs, by glob (repeatable; default: "
                         "the system's recorded signals)")
    ex.add_argument("--output", dest="expose", action="append", help=argparse.SUPPRESS)  # the older spelling
    ex.add_argument("--build-dir", default=None, help=build_dir_help)
    ex.set_defaults(func=_cmd_export)
    cc = command("crosscheck", "write FMI cross-check deliverables (_in.csv, _ref.csv, _ref.opt) for every FMU",
                 ["crosscheck", "crosscheck --out /tmp/xc", "crosscheck --fmi both"])
    cc.add_argument("--out", default=None, help="output folder (default: build/cross-check of the workspace)")
    cc.add_argument("--fmi", type=fmi_versions, default=["2.0"], metavar="VERSIONS",
                    help="FMI version(s): 2 (default; fmus/2.0/cs/linux64/...), 3 (fmus/3.0/cs/x86_64-linux/...), "
                         "2,3 or both")
    cc.add_argument("--build-dir", default=None, help=build_dir_help)
    cc.set_defaults(func=_cmd_crosscheck)
    tb = command("table", "print a paper's table computed from the implemented rule bases",
                 ["table seed001", "table seed000"])
    tb.add_argument("paper", help="seed001 (or seed000)")
    tb.set_defaults(func=_cmd_table)
    sw = command("sweep", "parameter sweep / Monte-Carlo study on Dask (local cluster by default)",
                 ["sweep pendulum-ffb --param plant.m=-15%:15%:5 --param plant.l=0.4:0.6:3",
                  "sweep twolink-ffb twolink-fb --param plant.p4=-15%:15% --sample lhs --samples 40",
                  "sweep car-fuzzy-ekf --seeds 1..20 --stop 5",
                  "sweep arm-robustness --resume", "sweep --spec my-sweep.yaml"])
    sw.add_argument("system", nargs="*",
                    help="systems (bundled names or YAML files; each gets the same points), or one bundled "
                         f"sweep specification's name ({', '.join(bundled_files('sweep'))})")
    sw.add_argument("--spec", metavar="NAME_OR_FILE",
                    help="sweep specification: a bundled one's name or a YAML file; options below add to or "
                         "replace it")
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
    from fuzzycosim.sweep import MAX_RUNS

    sw.add_argument("--max-runs", type=int, default=MAX_RUNS, metavar="N",
                    help=f"refuse a sweep of more than N runs, counted before any is built (default {MAX_RUNS:,})")
    sw.add_argument("--no-progress", action="store_true", help="no progress bar")
    sw.add_argument("--build-dir", default=None, help=build_dir_help)
    sw.set_defaults(func=_cmd_sweep)
    ls = command("list", "list the bundled systems (description, components, file)",
                 ["list", "list --files"])
    ls.add_argument("--files", action="store_true",
                    help="list every bundled file (systems, bases, scenarios, sweeps) and where it is")
    ls.set_defaults(func=_cmd_list)
    sh = command("show", "print a bundled file (system, scenario, sweep or base), e.g. to copy it as a template",
                 ["show pendulum-ffb", "show pendulum-ffb > my-system.yaml", "show arm-robustness"])
    sh.add_argument("name", help="a bundled file's name ('fuzzycosim list --files' lists them)")
    sh.set_defaults(func=_cmd_show)
    return p


def main(argv: list[str] | None = None, supervised: bool = False) -> int:
    """Entry point of the ``fuzzycosim`` command.

    Every failure is one line ``fuzzycosim: error: <what>`` and exit status 2 (input or
    environment), with ``--debug`` the traceback as well; Ctrl-C is ``interrupted`` with
    status 130 and ``SIGTERM`` status 143 (``SIGHUP`` 129, ``SIGQUIT`` 131, ``SIGUSR1`` 138;
    temporary folders are removed at exit either way, :mod:`fuzzycosim.orchestrator.scratch`).
    With ``supervised`` (the ``fuzzycosim`` command), ``run`` simulates in a child process
    (:mod:`fuzzycosim.supervisor`): a crash inside an FMU is one line, ``run.json`` says
    ``crashed`` and the status is 128 + signal.
    """
    args = _parser().parse_args(argv)
    level = logging.DEBUG if args.debug else logging.INFO if args.verbose else logging.WARNING
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    _progress_messages(not getattr(args, "no_progress", False) or level < logging.WARNING)
    install_signal_cleanup()
    if supervised and args.command == "run" and not args.in_process:
        from fuzzycosim.supervisor import supervise

        return supervise(lambda: _main(args), debug=args.debug)
    _enable_fault_handler()
    return _main(args)


def _main(args: argparse.Namespace) -> int:
    """:func:`main` after the arguments are parsed: the command and its one-line errors."""
    try:
        args.ws = Workspace.at(args.workspace)
        if getattr(args, "build_dir", "absent") is None:
            args.build_dir = str(args.ws.build)
        return int(args.func(args))
    except RunInterrupted as exc:
        print(f"fuzzycosim: {exc}", file=sys.stderr)
        return exit_status()
    except (OrchestratorError, SystemStructureError, ConfigurationError) as exc:
        return _fail(args, exc, str(exc))
    except KeyboardInterrupt:
        print("fuzzycosim: terminated" if terminated() else "fuzzycosim: interrupted", file=sys.stderr)
        return exit_status()
    except BrokenPipeError:  # output piped into a reader that closed (| head)
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except OSError as exc:
        where = f" {exc.filename}" if exc.filename else ""
        what = "disk full" if exc.errno == errno.ENOSPC else (exc.strerror or str(exc))
        return _fail(args, exc, f"cannot access{where}: {what}")
    except MemoryError as exc:
        return _fail(args, exc, "out of memory (the input asks for more than this machine has)")
    except RecursionError as exc:
        return _fail(args, exc, "input nested too deeply")
    except Exception as exc:  # noqa: BLE001 - the promised one line, whatever escaped
        first = (str(exc).splitlines() or [""])[0]
        return _fail(args, exc, f"internal error: {type(exc).__name__}: {first} "
                                "(please report it; --debug shows the traceback)")


def _progress_messages(enabled: bool) -> None:
    """Show what a command is doing ("building 17 FMUs", "compiling model kernels") on stderr."""
    log = logging.getLogger("fuzzycosim.progress")
    log.propagate = False
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(message)s"))
    log.handlers[:] = [handler]
    log.setLevel(logging.INFO if enabled else logging.WARNING)


def _enable_fault_handler() -> None:
    """On a crash inside an FMU's binary (segmentation fault, abort), say so on stderr with the
    Python stack (:mod:`faulthandler`) instead of ending without a word."""
    import faulthandler

    try:
        if not faulthandler.is_enabled():
            faulthandler.enable(file=sys.stderr, all_threads=False)
    except (AttributeError, OSError, ValueError):  # stderr without a file descriptor (captured)
        pass


def _fail(args: argparse.Namespace, exc: BaseException, text: str) -> int:
    """Print the one-line error (and with ``--debug`` the traceback); exit status 2."""
    if getattr(args, "debug", False):
        import traceback

        traceback.print_exception(exc, file=sys.stderr)
    print(f"fuzzycosim: error: {text or type(exc).__name__}", file=sys.stderr)
    return 2


def console_main() -> None:
    """The ``fuzzycosim`` console script: :func:`main`, and its status as exit status.

    A process that loaded FMUs built on pythonfmu's wrapper cannot finalize normally;
    :func:`orchestrator.quirks.exit_process` ends it then (and only then).
    """
    from fuzzycosim.orchestrator.quirks import exit_process

    status = main(supervised=True)
    exit_process(status)
    sys.exit(status)


if __name__ == "__main__":  # pragma: no cover
    console_main()
