"""``python -m benchmarks.init_scaling``: initialization time against the number of components.

Chains of N no-op FMUs (``c0.y -> c1.x -> ...``), N = 1,000, 3,000 and 10,000: loading
the YAML system, initializing (instantiate, set up, initialization mode, initial outputs
in dependency order, exit) and one base step, each in a fresh process. Linear time means
a constant time per component; the last line prints the ratio of the per-component times
of the largest and the smallest chain (1.0 = linear; the quadratic scheduler this
replaces gave about 10 between 1,000 and 10,000). Not a test: absolute times depend on
the machine and its load.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

__all__ = ["chain_system", "main", "measure"]

ROOT = Path(__file__).resolve().parent.parent
SIZES = (1_000, 3_000, 10_000)


def chain_system(folder: Path, n: int) -> Path:
    """Write a YAML system of ``n`` no-op FMUs in a chain; return its path."""
    lines = [f"name: chain-{n}", "description: no-op chain (initialization benchmark)",
             "stop_time: 0.002", "step_size: 0.001", "algorithm: gauss-seidel", "components:"]
    lines += [f"  c{i}: {{fmu: NoOp}}" for i in range(n)]
    lines += ["connections:"] + [f"  - [c{i}.y, c{i + 1}.x]" for i in range(n - 1)]
    lines += ["record: []"]
    path = folder / f"chain-{n}.yaml"
    path.write_text("\n".join(lines) + "\n")
    return path


def measure(n: int, build_dir: Path) -> dict[str, float]:
    """Load, initialize, step and close a chain of ``n`` in this process; seconds of each."""
    from benchmarks.noop import build_noop
    from fuzzycosim.orchestrator.execution import Execution
    from fuzzycosim.orchestrator.loader import load_system

    fmu_dir = build_noop(build_dir)
    with tempfile.TemporaryDirectory() as tmp:
        path = chain_system(Path(tmp), n)
        t0 = time.perf_counter()
        system = load_system(path)
        t1 = time.perf_counter()
        ex = Execution(system, fmu_dir)
        ex.initialize()
        t2 = time.perf_counter()
        ex.step()
        t3 = time.perf_counter()
        ex.close()
        t4 = time.perf_counter()
    return {"n": n, "load_s": t1 - t0, "init_s": t2 - t1, "step_s": t3 - t2, "close_s": t4 - t3}


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if args and args[0] == "--one":
        print(json.dumps(measure(int(args[1]), Path(args[2]))))
        return 0
    build_dir = ROOT / "build"
    sizes = [int(a) for a in args] or list(SIZES)
    rows = []
    print("| components | load (s) | initialize (s) | one step (ms) | close (s) | initialize per component (us) |")
    print("|---:|---:|---:|---:|---:|---:|")
    for n in sizes:
        proc = subprocess.run([sys.executable, "-m", "benchmarks.init_scaling", "--one", str(n), str(build_dir)],
                              capture_output=True, text=True, cwd=ROOT, check=False)
        if proc.returncode != 0:
            print(f"chain of {n}: failed: {proc.stderr.strip()[-300:]}")
            return 1
        r = json.loads(proc.stdout.strip().splitlines()[-1])
        rows.append(r)
        print(f"| {n} | {r['load_s']:.2f} | {r['init_s']:.2f} | {1e3 * r['step_s']:.1f} | {r['close_s']:.2f} "
              f"| {1e6 * r['init_s'] / n:.0f} |")
    if len(rows) > 1:
        a, b = rows[0], rows[-1]
        ratio = (b["init_s"] / b["n"]) / (a["init_s"] / a["n"])
        print(f"\nper-component initialization time, {b['n']} vs {a['n']} components: ratio {ratio:.2f} "
              "(1.0 = linear)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
