"""``python -m benchmarks``: wall time of each scenario, side by side in one run.

For each scenario: our orchestrator on the FMUs, libcosim on the same ``.ssp`` (in a
child process, ``simulate_until``), and, where one exists, the monolithic reference (the
same functions, no FMI). Prints wall time, steps per second, real-time factor,
microseconds per FMU step and the ratios ours / monolithic and ours / libcosim, medians
of ``--repeat`` repetitions. Not a test: absolute times depend on the machine's load.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def _ours(ssp: Path, fmu_dir: Path, stop: float) -> tuple[float, int, int]:
    from orchestrator.execution import Execution
    from orchestrator.structure import load_system

    system = load_system(ssp)
    ex = Execution(system, fmu_dir, stop_time=stop)
    t0 = time.perf_counter()
    ex.run()
    wall = time.perf_counter() - t0
    fmu_steps = sum(ex.n_steps // c.decimation for c in system.components.values())
    return wall, ex.n_steps, fmu_steps


def _libcosim(ssp: Path, stop: float) -> float:
    out = Path("/tmp") / f"fcs_bench_{ssp.stem}.npz"
    subprocess.run([sys.executable, "-m", "benchmarks.libcosim_run", str(ssp), str(out), "--stop", repr(stop),
                    "--time-only"], check=True, cwd=str(ROOT), capture_output=True)
    return float(np.load(out)["wall_time"])


def _monolithic(name: str, stop: float, build_dir: Path) -> float | None:
    if name not in ("pendulum-ffb", "pendulum-fb"):
        return None
    from benchmarks.monolithic import run_pendulum
    from orchestrator.cli import ensure_design
    from orchestrator.structure import load_system

    system = load_system(name)
    rec = ensure_design(system, build_dir)
    ov = {f"{rec['component']}.{k}": v for k, v in rec["parameters"].items()}
    t0 = time.perf_counter()
    run_pendulum(system, ov, n_steps=round(stop / system.step_size))
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--systems", nargs="*", default=["pendulum-ffb", "pendulum-fb", "twolink-ffb", "coop-robots",
                                                    "car-fuzzy-ekf"])
    p.add_argument("--stop", type=float, default=2.0, help="simulated seconds per run")
    p.add_argument("--repeat", type=int, default=3)
    a = p.parse_args(argv)
    from orchestrator.cli import ensure_built, pack_systems

    build = ROOT / "build"
    ensure_built(build / "fmus")
    ssps = {s.stem: s for s in pack_systems(build, a.systems)}
    print(f"{'system':16s} {'ours s':>8s} {'steps/s':>9s} {'RTF':>6s} {'us/FMU step':>11s} "
          f"{'mono s':>7s} {'libcosim s':>10s} {'ours/mono':>9s} {'ours/libcosim':>13s}")
    for name in a.systems:
        ours, mono, lc = [], [], []
        for _ in range(a.repeat):
            w, n, fs = _ours(ssps[name], build / "fmus", a.stop)
            ours.append(w)
            m = _monolithic(name, a.stop, build)
            if m is not None:
                mono.append(m)
            lc.append(_libcosim(ssps[name], a.stop))
        o = statistics.median(ours)
        mo = statistics.median(mono) if mono else None
        lo = statistics.median(lc)
        print(f"{name:16s} {o:8.2f} {n / o:9.0f} {a.stop / o:6.2f} {1e6 * o / fs:11.1f} "
              f"{(f'{mo:7.2f}' if mo else '      -')} {lo:10.2f} {(f'{o / mo:9.2f}' if mo else '        -')} "
              f"{o / lo:13.2f}")
    from orchestrator.fmu import exit_without_finalization

    sys.stdout.flush()
    exit_without_finalization(0)
    return 0


if __name__ == "__main__":
    sys.exit(main())
