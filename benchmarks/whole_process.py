"""Whole processes side by side: the CLI run with its recording against libcosim with a file observer.

Ours is ``fuzzycosim run <system> --stop T --no-progress`` in a fresh interpreter: imports,
loading the FMUs, the model kernels from the per-user cache, initialization, stepping, the
recording as the system configures it (``results.csv``, ``run.json``, metrics). libcosim runs
in a fresh interpreter too, on the same ``.ssp``, with a file observer (``LogConfig.xml``)
recording the variables of our ``results.csv`` at the system's record decimation. Both are
timed from the process start to its exit, one after the other in each repetition (they
share the machine's momentary load); the FMUs are built, the designs made and the kernels
cached before (an untimed run of each first).

``python -m benchmarks.whole_process [--systems ...] [--stop T] [--repeat N]`` prints the
table alone; ``python -m benchmarks`` prints it as its part 4.
"""

from __future__ import annotations

import argparse
import csv
import logging
import statistics
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path
from xml.sax.saxutils import quoteattr

__all__ = ["bench_whole", "libcosim_process", "log_config", "ours_process"]

logger = logging.getLogger(__name__)

ROOT = Path(__file__).resolve().parent.parent

#: the libcosim child: ``SSP_DIR LOGCONFIG OUT_DIR STOP``
LIBCOSIM_CHILD = r"""
import sys
from ctypes import POINTER, c_char_p
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy._internal import libcosimc, wrap_function
log_output_level(CosimLogLevel.ERROR)
ssp, cfg, out, stop = sys.argv[1], sys.argv[2], sys.argv[3], float(sys.argv[4])
ex = CosimExecution.from_ssp_file(ssp)
create = wrap_function(lib=libcosimc(), funcname="cosim_file_observer_create_from_cfg",
                       argtypes=[c_char_p, c_char_p], restype=POINTER(CosimObserver))
obs = CosimObserver(CosimObserver._CosimObserver__create_key, create(out.encode(), cfg.encode()))
ex.add_observer(observer=obs)
if not ex.simulate_until(target_time=round(stop * 1e9)):
    raise SystemExit(f"libcosim failed: {ex.status()}")
del ex, obs
"""


def log_config(variables: list[str], decimation: int) -> str:
    """libcosim's file-observer configuration recording ``instance.variable`` names.

    Parameters
    ----------
    variables : list of str
        ``instance.variable`` (structured names such as ``plant.pose[1]`` included).
    decimation : int
        Every how many steps of each simulator a row is written.

    Returns
    -------
    str
        ``LogConfig.xml`` text (one ``<simulator>`` per instance, file names without time stamps).
    """
    by_inst: dict[str, list[str]] = defaultdict(list)
    for v in variables:
        inst, _, name = v.partition(".")
        by_inst[inst].append(name)
    lines = ['<?xml version="1.0" encoding="utf-8"?>', '<simulators timeStampedFileNames="false">']
    for inst, names in by_inst.items():
        lines.append(f"  <simulator name={quoteattr(inst)} decimationFactor=\"{int(decimation)}\">")
        lines += [f"    <variable name={quoteattr(n)}/>" for n in names]
        lines.append("  </simulator>")
    lines.append("</simulators>")
    return "\n".join(lines) + "\n"


def ours_process(system: str, stop: float, out: Path) -> float:
    """Wall time (s) of ``fuzzycosim run system --stop stop`` as a fresh process writing into ``out``."""
    cmd = [sys.executable, "-c", "import sys; from fuzzycosim.cli import console_main; sys.exit(console_main())",
           "--workspace", str(ROOT), "run", system, "--stop", repr(stop), "--no-progress", "--out", str(out)]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"fuzzycosim run {system} failed: {proc.stderr[-500:]}")
    return wall


def _recorded(out: Path) -> list[str]:
    with open(out / "results.csv", newline="") as fh:
        head = next(csv.reader(fh))
    return [h for h in head if h != "time"]


def libcosim_process(ssp_dir: Path, stop: float, config: Path, out: Path) -> float:
    """Wall time (s) of a fresh process running libcosim on the extracted ``.ssp`` with the file observer."""
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", LIBCOSIM_CHILD, str(ssp_dir), str(config), str(out), repr(stop)],
                          cwd=ROOT, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"libcosim failed: {proc.stderr[-500:]}")
    return wall


def bench_whole(names: list[str], stops: dict[str, float], ssps: dict[str, Path], repeat: int) -> list[dict]:
    """Time ours and libcosim as whole processes on each system; print and return one row each.

    Parameters
    ----------
    names : list of str
        Systems.
    stops : dict
        Simulated seconds per system.
    ssps : dict
        The ``.ssp`` of each system (``fuzzycosim.app.pack_systems``).
    repeat : int
        Repetitions (medians are reported, the ratio as the median of each repetition's ratio).
    """
    from fuzzycosim.orchestrator.loader import load_system
    from fuzzycosim.orchestrator.ssp import safe_extract

    print(f"   {'system':20s} {'sim s':>5s} {'ours s':>7s} {'libcosim s':>10s} {'ours/libcosim':>13s} "
          f"{'RTF ours':>8s} {'RTF libcosim':>12s} {'recorded':>8s}")
    rows = []
    for name in names:
        stop = stops[name]
        system = load_system(name)
        with tempfile.TemporaryDirectory(prefix="fcs_whole_") as tmp:
            work = Path(tmp)
            try:
                ours_process(name, stop, work / "warm")  # untimed: design, kernels cached
                variables = _recorded(work / "warm")
                config = work / "LogConfig.xml"
                config.write_text(log_config(variables, system.study.record_decimation))
                safe_extract(ssps[name], work / "ssp")
                libcosim_process(work / "ssp", stop, config, work / "lc-warm")
                ours, lc = [], []
                for k in range(repeat):
                    ours.append(ours_process(name, stop, work / f"ours-{k}"))
                    lc.append(libcosim_process(work / "ssp", stop, config, work / f"lc-{k}"))
            except Exception as exc:  # one system failing must not lose the others' numbers
                print(f"   {name:20s} failed: {type(exc).__name__}: {str(exc)[:200]}")
                continue
        o, lo = statistics.median(ours), statistics.median(lc)
        r = statistics.median(x / y for x, y in zip(ours, lc, strict=True))
        rows.append({"system": name, "stop": stop, "ours_s": o, "libcosim_s": lo, "ours/libcosim": r,
                     "rtf_ours": stop / o, "rtf_libcosim": stop / lo, "recorded": len(variables)})
        print(f"   {name:20s} {stop:5g} {o:7.2f} {lo:10.2f} {r:13.2f} {stop / o:8.2f} {stop / lo:12.2f} "
              f"{len(variables):8d}")
        sys.stdout.flush()
    return rows


def main(argv: list[str] | None = None) -> int:
    from benchmarks.__main__ import SCENARIOS
    from fuzzycosim.app import ensure_built, pack_systems

    p = argparse.ArgumentParser(prog="python -m benchmarks.whole_process", description=__doc__.splitlines()[0])
    p.add_argument("--systems", nargs="*", help=f"systems (default: {', '.join(SCENARIOS)})")
    p.add_argument("--stop", type=float, help="simulated seconds per run (default: 10 x the benchmark's)")
    p.add_argument("--repeat", type=int, default=3)
    a = p.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    build = ROOT / "build"
    ensure_built(build / "fmus")
    names = a.systems or list(SCENARIOS)
    ssps = {s.stem: s for s in pack_systems(build, names)}
    stops = {n: a.stop or 10 * SCENARIOS.get(n, 1.0) for n in names}
    print(f"whole processes, medians of {a.repeat} repetitions")
    bench_whole(names, stops, ssps, a.repeat)
    return 0


if __name__ == "__main__":
    sys.exit(main())
