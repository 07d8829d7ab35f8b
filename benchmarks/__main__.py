"""``python -m benchmarks``: the co-simulation against its limits, side by side in one run.

1. Orchestration overhead on two no-op FMUs in a loop (20,000 steps): the raw FMI calls
   in a tight ctypes loop (the floor any master pays for these FMUs), a naive fmpy loop
   (``setReal``/``doStep``/``getReal`` with Python lists), our orchestrator, libcosim
   and the same models without FMI. Overhead = ours - raw FMI, per FMU step.
2. Every paper scenario: the monolithic limit (:mod:`benchmarks.direct`: the same model
   classes stepped in one process, the time inside their ``do_step`` alone: no FMI, no
   master, no data exchange), our orchestrator with the FMUs, and libcosim on the
   same ``.ssp`` (in this process, ``simulate_until``): wall time, steps per second,
   real-time factor, microseconds per FMU step, ours / monolithic, ours / libcosim.
3. Memory: peak RSS of a fresh process after 10^5 and 10^6 base steps of the no-op
   pair with decimated recording (every 100th step streamed to CSV).
4. Whole processes (:mod:`benchmarks.whole_process`): ``fuzzycosim run`` with its
   recording as configured against libcosim with a file observer recording the same
   variables, each a fresh process timed from start to exit, side by side per scenario.

Times are of the stepping (initialization excluded everywhere: libcosim's
``simulate_until`` is timed after ``from_ssp_file``, ours and the monolithic run after
instantiation). Before the timed repetitions of a scenario, ours and the monolithic run
each take a few untimed steps, so that the models' compiled kernels are loaded from the
per-user cache (or compiled) outside the timing; the first line says whether the kernels
are compiled (:mod:`controllers.jit`). Real-time factors are given side by side: ours,
the monolithic limit and libcosim. Medians of ``--repeat`` repetitions; the targets are printed next to the
ratios. Not a test: absolute times depend on the machine and its load, ratios much less.
"""

from __future__ import annotations

import argparse
import ctypes
import json
import logging
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

#: scenarios timed by default and the simulated seconds of each run
SCENARIOS = {
    "pendulum-ffb": 2.0, "pendulum-fb": 2.0, "twolink-ffb": 2.0, "twolink-fb": 2.0,
    "twolink-tsffa-thm1": 2.0, "twolink-tsffa-thm3": 2.0, "coop-robots": 1.0,
    "car-fuzzy-ekf": 1.0, "car-fuzzy-noekf": 1.0, "car-fuzzy-raw": 1.0, "car-const-ekf": 1.0,
    "car-const-noekf": 1.0,
}  # car-linear-ekf diverges within 0.02 s (seed 002 (66)): not a speed benchmark
TARGETS = {"overhead_us": 3.0, "ours/mono": 1.3, "ours/libcosim": 0.25, "car_rtf": 5.0}


def _design_overrides(system, build_dir: Path) -> dict[str, float]:  # noqa: ANN001
    from fuzzycosim.app import design_overrides, ensure_design

    return design_overrides(ensure_design(system, build_dir)) if system.study.design else {}


def _ours(system, fmu_dir: Path, overrides: dict[str, float], stop: float) -> tuple[float, int, int]:  # noqa: ANN001
    from fuzzycosim.orchestrator.execution import Execution

    ex = Execution(system, fmu_dir, stop_time=stop, parameter_overrides=overrides)
    ex.initialize()  # instantiation (module imports inside the FMUs) is not timed, as for the others
    t0 = time.perf_counter()
    ex.step_until(stop)
    wall = time.perf_counter() - t0
    ex.close()
    fmu_steps = sum(ex.n_steps // c.decimation for c in system.components.values())
    return wall, ex.n_steps, fmu_steps


def _direct(system, fmu_dir: Path, overrides: dict[str, float], stop: float,  # noqa: ANN001
            classes: dict[str, type] | None = None) -> float:
    from benchmarks.direct import run_direct

    _, run = run_direct(system, fmu_dir, overrides, stop, classes)
    return run.model_time


def _libcosim(ssp: Path, stop: float) -> float:
    """libcosim's ``simulate_until`` on the same ``.ssp``, in this process."""
    from benchmarks.libcosim_run import time_libcosim

    return time_libcosim(ssp, stop)


# ---------------------------------------------------------------------- 1. no-op pair
def _noop_pair(fmu_dir: Path, prefix: str) -> tuple[object, list[object]]:
    """Two initialized NoOp instances for the hand-written loops."""
    from fuzzycosim.orchestrator.fmu import FmuInstance, load_image

    img = load_image(fmu_dir / "NoOp.fmu")
    insts = [FmuInstance(f"{prefix}{i}", img) for i in range(2)]
    for inst in insts:
        inst.instantiate()
        inst.setup_experiment(0.0, None)
        inst.enter_initialization_mode()
        inst.exit_initialization_mode()
    return img, insts


def _raw_fmi_loop(fmu_dir: Path, n: int, h: float) -> float:
    """Two NoOp instances, the FMI calls a Gauss-Seidel master must make, nothing else."""
    img, insts = _noop_pair(fmu_dir, "raw")
    vr_x = (ctypes.c_uint * 1)(img.variable("x", "bench").valueReference)
    vr_y = (ctypes.c_uint * 1)(img.variable("y", "bench").valueReference)
    buf = (ctypes.c_double * 1)()
    f = [i._fmu._functions for i in insts]
    comps = [i._fmu.component for i in insts]
    set_, step_, get_ = [ff["fmi2SetReal"] for ff in f], [ff["fmi2DoStep"] for ff in f], [ff["fmi2GetReal"] for ff in f]
    t0 = time.perf_counter()
    for k in range(n):
        t = k * h
        for j in (0, 1):
            set_[j](comps[j], vr_x, 1, buf)
            step_[j](comps[j], t, h, 1)
            get_[j](comps[j], vr_y, 1, buf)
    wall = time.perf_counter() - t0
    for inst in insts:
        inst.terminate()
        inst.free()
    return wall


def _fmpy_naive_loop(fmu_dir: Path, n: int, h: float) -> float:
    """The same with fmpy's high-level calls and Python lists."""
    img, insts = _noop_pair(fmu_dir, "naive")
    vx, vy = img.variable("x", "bench").valueReference, img.variable("y", "bench").valueReference
    fm = [i._fmu for i in insts]
    y = [0.0]
    t0 = time.perf_counter()
    for k in range(n):
        t = k * h
        for j in (0, 1):
            fm[j].setReal([vx], y)
            fm[j].doStep(t, h)
            y = fm[j].getReal([vy])
    wall = time.perf_counter() - t0
    for inst in insts:
        inst.terminate()
        inst.free()
    return wall


def _wrapper_child(fmu_dir: str, n: int, repeat: int) -> None:
    """The raw FMI loop on pythonfmu's wrapper (printed as JSON); its own process, which ends
    with ``os._exit`` (the wrapper cannot be torn down, see ``orchestrator.quirks``)."""
    from fuzzycosim.orchestrator.quirks import exit_process

    walls = [_raw_fmi_loop(Path(fmu_dir), n, 1e-3) for _ in range(repeat)]
    print(json.dumps(walls))
    sys.stdout.flush()
    exit_process(0)


def _wrapper_raw_fmi(build_dir: Path, n: int, repeat: int) -> list[float]:
    from benchmarks.noop import build_noop

    fmu_dir = build_noop(build_dir, runtime="pythonfmu")
    proc = subprocess.run([sys.executable, "-m", "benchmarks", "--wrapper-child", str(fmu_dir), "--repeat",
                           str(repeat), "--wrapper-steps", str(n)], cwd=str(ROOT), capture_output=True, text=True,
                          check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"pythonfmu wrapper run failed: {proc.stderr.strip()[-300:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def bench_noop(build_dir: Path, repeat: int, n: int = 20_000) -> dict[str, float]:
    """Microseconds per FMU step of each way of running the no-op pair (medians)."""
    from benchmarks.noop import build_noop, noop_system
    from benchmarks.noop.model import NoOpSlave
    from fuzzycosim.app import ensure_built
    from fuzzycosim.orchestrator.binding import bind
    from fuzzycosim.orchestrator.loader import load_system
    from fuzzycosim.orchestrator.ssp import write_ssp

    ensure_built(build_dir / "fmus")
    fmu_dir = build_noop(build_dir)
    h = 1e-3
    system = load_system(noop_system(build_dir, stop=n * h, step=h))
    ssp = build_dir / "bench" / "noop-pair.ssp"
    write_ssp(bind(system, fmu_dir), ssp)
    fmu_steps = 2 * n
    res: dict[str, list[float]] = {k: [] for k in ("raw FMI", "raw FMI, pythonfmu wrapper", "fmpy naive", "ours",
                                                    "libcosim", "no FMI")}
    for k in range(max(7, repeat)):  # cheap runs: more repetitions against the machine's noise
        res["raw FMI"].append(_raw_fmi_loop(fmu_dir, n, h))
        res["raw FMI, pythonfmu wrapper"] += _wrapper_raw_fmi(build_dir, n, 1)
        res["fmpy naive"].append(_fmpy_naive_loop(fmu_dir, n, h))
        res["ours"].append(_ours(system, fmu_dir, {}, n * h)[0])
        if k < repeat:
            res["libcosim"].append(_libcosim(ssp, n * h))
        res["no FMI"].append(_direct(system, fmu_dir, {}, n * h, {NoOpSlave.fmu_name: NoOpSlave}))
    return {k: 1e6 * statistics.median(v) / fmu_steps for k, v in res.items()}


# ---------------------------------------------------------------------- 3. memory
def _memory_child(steps: int, build_dir: Path) -> None:
    import resource

    from benchmarks.noop import build_noop, noop_system
    from fuzzycosim.orchestrator.execution import Execution
    from fuzzycosim.orchestrator.loader import load_system
    from fuzzycosim.orchestrator.observer import Recorder

    fmu_dir = build_noop(build_dir)
    h = 1e-3
    system = load_system(noop_system(build_dir, stop=steps * h, step=h, decimation=100, record=True))
    with tempfile.TemporaryDirectory() as d:
        ex = Execution(system, fmu_dir)
        ex.add_observer(Recorder(system.study.record, 100, Path(d) / "results.csv", keep=False))
        ex.run()
        rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
        size = (Path(d) / "results.csv").stat().st_size
    print(json.dumps({"steps": steps, "peak_rss_mb": rss, "csv_bytes": size}))
    sys.stdout.flush()


def bench_memory(build_dir: Path, steps: list[int]) -> list[dict[str, float]]:
    out = []
    for n in steps:
        proc = subprocess.run([sys.executable, "-m", "benchmarks", "--memory-child", str(n)], cwd=str(ROOT),
                              capture_output=True, text=True)
        if proc.returncode != 0:
            raise RuntimeError(f"memory run of {n} steps failed: {proc.stderr.strip()[-500:]}")
        out.append(json.loads(proc.stdout.strip().splitlines()[-1]))
    return out


# ---------------------------------------------------------------------- main
def _machine() -> str:
    cpu = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, {platform.system()}"


def markdown(report: dict) -> str:
    """The benchmark's results as Markdown tables (ratios first, as the README quotes them)."""
    out = [f"Machine: {report['machine']}; medians of {report['repeat']} repetitions; "
           f"{report.get('kernels', '')}.", ""]
    noop = report.get("noop")
    if noop:
        out += ["| two no-op FMUs | us per FMU step | / raw FMI |", "|---|---|---|"]
        for k in ("no FMI", "raw FMI", "raw FMI, pythonfmu wrapper", "fmpy naive", "ours", "libcosim"):
            out.append(f"| {k} | {noop[k]:.2f} | {noop[k] / noop['raw FMI']:.2f} |")
        out += ["", f"Orchestration overhead (ours - raw FMI): {noop['overhead_us']:.2f} us per FMU step "
                f"(target <= {TARGETS['overhead_us']:g}); ours / libcosim {noop['ours'] / noop['libcosim']:.2f}.",
                f"FMU runtime cost (raw FMI - no FMI): {noop['runtime_us']:.2f} us per FMU step against "
                f"{noop['pythonfmu_wrapper_us']:.2f} us for pythonfmu's wrapper "
                f"(ratio {noop['runtime_us'] / noop['pythonfmu_wrapper_us']:.2f}, target <= 0.5).", ""]
    rows = report.get("scenarios") or []
    if rows:
        out += ["| scenario | real-time factor: ours | monolithic | libcosim | ours / monolithic | "
                "ours / libcosim | us per FMU step |", "|---|---|---|---|---|---|---|"]
        for r in rows:
            out.append(f"| `{r['system']}` | {r['rtf']:.2f} | {r['rtf_mono']:.2f} | {r['rtf_libcosim']:.2f} | "
                       f"{r['ours/mono']:.2f} | {r['ours/libcosim']:.2f} | {r['us_per_fmu_step']:.1f} |")
        out.append("")
    mem = report.get("memory") or []
    if mem:
        out += ["| base steps (no-op pair, every 100th recorded) | peak RSS (MB) |", "|---|---|"]
        out += [f"| {r['steps']:,} | {r['peak_rss_mb']:.1f} |" for r in mem]
        out.append("")
    return "\n".join(out)


def _missing_dependencies() -> list[str]:
    """The packages the benchmark needs that are not installed (libcosim: ``libcosimpy``)."""
    import importlib.util

    return [m for m in ("libcosimpy", "fmpy", "numpy") if importlib.util.find_spec(m) is None]


def main(argv: list[str] | None = None) -> int:
    missing = _missing_dependencies()
    if missing:
        print(f"benchmarks: missing package(s) {', '.join(missing)} (pip install '.[test]')", file=sys.stderr)
        return 2
    p = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__.splitlines()[0])
    p.add_argument("--systems", nargs="*", help=f"scenarios (default: {', '.join(SCENARIOS)})")
    p.add_argument("--stop", type=float, help="simulated seconds per run (default: per scenario, 1-2 s)")
    p.add_argument("--repeat", type=int, default=5)
    p.add_argument("--no-noop", action="store_true", help="skip the no-op pair")
    p.add_argument("--no-memory", action="store_true", help="skip the memory runs")
    p.add_argument("--memory-steps", type=int, nargs="*", default=[100_000, 1_000_000])
    p.add_argument("--no-whole", action="store_true", help="skip the whole-process runs")
    p.add_argument("--whole-stop", type=float,
                   help="simulated seconds of the whole-process runs (default: 5 x each scenario's)")
    p.add_argument("--json", help="also write the results to this JSON file")
    p.add_argument("--markdown", help="also write the results as Markdown tables to this file")
    p.add_argument("--memory-child", type=int, help=argparse.SUPPRESS)
    p.add_argument("--wrapper-child", help=argparse.SUPPRESS)
    p.add_argument("--wrapper-steps", type=int, default=20_000, help=argparse.SUPPRESS)
    a = p.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    build = ROOT / "build"
    if a.memory_child:
        _memory_child(a.memory_child, build)
        return 0
    if a.wrapper_child:
        _wrapper_child(a.wrapper_child, a.wrapper_steps, a.repeat)
        return 0
    from fuzzycosim.app import ensure_built, pack_systems
    from fuzzycosim.orchestrator.loader import load_system

    ensure_built(build / "fmus")
    from fuzzycosim.controllers import jit

    report: dict[str, object] = {"machine": _machine(), "repeat": a.repeat, "kernels": jit.status()}
    print(f"machine: {report['machine']}; medians of {a.repeat} repetitions\n{jit.status()}")
    if not a.no_noop:
        noop = bench_noop(build, a.repeat)
        report["noop"] = noop
        overhead = noop["ours"] - noop["raw FMI"]
        report["noop"]["overhead_us"] = overhead
        print("\n1. two no-op FMUs, 20,000 steps: microseconds per FMU step")
        for k, v in noop.items():
            if k not in ("overhead_us", "runtime_us", "pythonfmu_wrapper_us"):
                print(f"   {k:12s} {v:8.2f}")
        print(f"   orchestration overhead (ours - raw FMI): {overhead:.2f} us per FMU step "
              f"(target <= {TARGETS['overhead_us']:g}); ours / libcosim {noop['ours'] / noop['libcosim']:.2f}")
        own = noop["raw FMI"] - noop["no FMI"]
        wrapper = noop["raw FMI, pythonfmu wrapper"] - noop["no FMI"]
        report["noop"]["runtime_us"] = own
        report["noop"]["pythonfmu_wrapper_us"] = wrapper
        print(f"   FMU runtime cost (raw FMI - no FMI, 3 FMI calls per FMU step): ours {own:.2f} us, "
              f"pythonfmu's wrapper {wrapper:.2f} us, ratio {own / wrapper:.2f} (target <= 0.5)")
    names = a.systems or list(SCENARIOS)
    ssps = {s.stem: s for s in pack_systems(build, names)}
    print("\n2. scenarios (mono = time inside the same model classes' do_step, no FMI, no master)")
    print(f"   {'system':20s} {'sim s':>5s} {'ours s':>7s} {'steps/s':>8s} {'RTF':>6s} {'us/FMU step':>11s} "
          f"{'mono s':>7s} {'libcosim s':>10s} {'ours/mono':>9s} {'ours/libcosim':>13s} "
          f"{'RTF mono':>8s} {'RTF libcosim':>12s}")
    rows = []
    failures: list[str] = []
    for name in names:
        system = load_system(name)
        stop = a.stop or SCENARIOS.get(name, 1.0)
        ov = _design_overrides(system, build)
        ours, mono, lc = [], [], []
        try:
            warm = 10 * max(c.decimation for c in system.components.values()) * system.step_size
            _ours(system, build / "fmus", ov, warm)  # untimed: kernels loaded or compiled
            _direct(system, build / "fmus", ov, warm)
            for _ in range(a.repeat):
                w, n, fs = _ours(system, build / "fmus", ov, stop)
                ours.append(w)
                mono.append(_direct(system, build / "fmus", ov, stop))
                lc.append(_libcosim(ssps[system.name], stop))
        except Exception as exc:  # one scenario failing must not lose the others' numbers
            print(f"   {name:20s} failed: {type(exc).__name__}: {str(exc)[:200]}")
            failures.append(f"{name}: {type(exc).__name__}: {str(exc)[:200]}")
            continue
        o, m, lo = statistics.median(ours), statistics.median(mono), statistics.median(lc)
        # ratios: median over the repetitions of each repetition's ratio (the three runs of a
        # repetition follow one another, so they share the machine's momentary load)
        rm = statistics.median(x / y for x, y in zip(ours, mono, strict=True))
        rl = statistics.median(x / y for x, y in zip(ours, lc, strict=True))
        row = {"system": name, "stop": stop, "ours_s": o, "steps_per_s": n / o, "rtf": stop / o,
               "us_per_fmu_step": 1e6 * o / fs, "mono_s": m, "libcosim_s": lo, "ours/mono": rm,
               "ours/libcosim": rl, "rtf_mono": stop / m, "rtf_libcosim": stop / lo}
        rows.append(row)
        print(f"   {name:20s} {stop:5g} {o:7.2f} {n / o:8.0f} {stop / o:6.2f} {1e6 * o / fs:11.1f} "
              f"{m:7.2f} {lo:10.2f} {rm:9.2f} {rl:13.2f} {stop / m:8.2f} {stop / lo:12.2f}")
        sys.stdout.flush()
    report["scenarios"] = rows
    if rows:
        worst_m = max(r["ours/mono"] for r in rows)
        worst_l = max(r["ours/libcosim"] for r in rows)
        cars = [r for r in rows if r["system"].startswith("car-") and r["system"] != "car-linear-ekf"]
        print(f"   worst ours/mono {worst_m:.2f} (target <= {TARGETS['ours/mono']:g}); worst ours/libcosim "
              f"{worst_l:.2f} (target <= {TARGETS['ours/libcosim']:g})"
              + (f"; slowest car case {min(r['rtf'] for r in cars):.2f} x real time "
                 f"(target >= {TARGETS['car_rtf']:g})" if cars else ""))
    if not a.no_memory:
        mem = bench_memory(build, a.memory_steps)
        report["memory"] = mem
        print("\n3. memory, no-op pair with every 100th step recorded (fresh process each)")
        for r in mem:
            print(f"   {r['steps']:>9d} steps: peak RSS {r['peak_rss_mb']:.1f} MB, CSV {r['csv_bytes'] / 1e6:.2f} MB")
        if len(mem) > 1:
            print(f"   peak RSS ratio {mem[-1]['peak_rss_mb'] / mem[0]['peak_rss_mb']:.3f} for "
                  f"{mem[-1]['steps'] / mem[0]['steps']:g} x the steps")
    if not a.no_whole:
        from benchmarks.whole_process import bench_whole

        print("\n4. whole processes: fuzzycosim run with its recording against libcosim with a file observer "
              "recording the same variables (start to exit)")
        stops = {n: a.whole_stop or 5 * (a.stop or SCENARIOS.get(n, 1.0)) for n in names}
        report["whole_process"] = bench_whole(names, stops, ssps, a.repeat)
    if a.json:
        Path(a.json).write_text(json.dumps(report, indent=2) + "\n")
    if a.markdown:
        Path(a.markdown).write_text(markdown(report))
    sys.stdout.flush()
    if failures:
        print(f"benchmarks: {len(failures)} part(s) failed: " + "; ".join(failures), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
