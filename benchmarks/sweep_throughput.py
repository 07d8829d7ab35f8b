"""``python -m benchmarks.sweep_throughput``: sweep throughput with 1 and 2 local workers.

Runs the same sweep (``--runs`` co-simulations of ``--system``, ``--stop`` s each, a grid
over one plant parameter) on a ``LocalCluster`` of 1 worker, then of 2 workers (one
process each), side by side in one run, and prints runs per second, the 2 / 1 speed-up
ratio and the peak resident memory of a worker process. Not a test: absolute times
depend on the machine and its load.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

__all__ = ["main"]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks.sweep_throughput", description=__doc__.splitlines()[0])
    p.add_argument("--system", default="pendulum-ffb")
    p.add_argument("--param", default="plant.m=-10%:10%")
    p.add_argument("--runs", type=int, default=12)
    p.add_argument("--stop", type=float, default=3.0)
    p.add_argument("--workers", type=int, nargs="*", default=[1, 2])
    p.add_argument("--json", help="also write the results to this JSON file")
    a = p.parse_args(argv)
    from fuzzycosim.sweep import SweepSpec, parse_range, read_table, run_sweep

    spec = SweepSpec((a.system,), (parse_range(f"{a.param}:{a.runs}"),), stop=a.stop)
    results = []
    for n in a.workers:
        with tempfile.TemporaryDirectory() as d:
            meta = run_sweep(spec, Path(d), workers=n, progress=False)
            rows = read_table(Path(d))
        rss = max(r["worker_peak_rss_mb"] for r in rows)
        results.append({"workers": n, "runs": len(rows), "ok": meta["ok"],
                        "run_phase_s": meta["run_phase_wall_time_s"], "runs_per_s": meta["runs_per_second"],
                        "mean_run_s": sum(r["wall_time_s"] for r in rows) / len(rows), "worker_peak_rss_mb": rss})
        r = results[-1]
        print(f"{n} worker(s): {r['runs']} runs of {a.system} ({a.stop:g} s each) in {r['run_phase_s']:.1f} s, "
              f"{r['runs_per_s']:.3f} runs/s, mean run {r['mean_run_s']:.2f} s, worker peak RSS {rss:.0f} MB")
        sys.stdout.flush()
    if len(results) > 1:
        base = results[0]["runs_per_s"]
        for r in results[1:]:
            print(f"throughput {r['workers']} / {results[0]['workers']} workers: {r['runs_per_s'] / base:.2f}")
    if a.json:
        Path(a.json).write_text(json.dumps(results, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
