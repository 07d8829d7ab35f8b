"""``python -m benchmarks.sweep_throughput``: sweep throughput with 1 and 2 local workers.

Runs the same sweep (``--runs`` co-simulations of ``--system``, ``--stop`` s each, a grid
over one plant parameter) on a ``LocalCluster`` of 1 worker, then of 2 workers (one
process each), side by side in one run, and prints runs per second, the 2 / 1 speed-up
ratio and the peak resident memory of a worker process. With ``--scheduler ADDRESS`` the
same sweep then runs on that external cluster too (for instance ``dask scheduler`` and
``dask worker --nworkers 2`` on loopback, see the README's "Running on a cluster"), and
its throughput is compared with the last local one. Not a test: absolute times depend on
the machine and its load.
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
    p.add_argument("--scheduler", help="also run on the cluster of this Dask scheduler (tcp://HOST:PORT)")
    p.add_argument("--json", help="also write the results to this JSON file")
    a = p.parse_args(argv)
    from fuzzycosim.sweep import SweepSpec, parse_range, read_table, run_sweep

    spec = SweepSpec((a.system,), (parse_range(f"{a.param}:{a.runs}"),), stop=a.stop)
    results = []
    local = [(n, None) for n in a.workers]
    for n, scheduler in local + ([(None, a.scheduler)] if a.scheduler else []):
        with tempfile.TemporaryDirectory() as d:
            meta = run_sweep(spec, Path(d), workers=n, scheduler=scheduler, progress=False)
            rows = read_table(Path(d))
        rss = max(r["worker_peak_rss_mb"] for r in rows)
        n = meta["cluster"]["workers"]
        results.append({"cluster": meta["cluster"]["kind"], "workers": n, "runs": len(rows), "ok": meta["ok"],
                        "run_phase_s": meta["run_phase_wall_time_s"], "runs_per_s": meta["runs_per_second"],
                        "mean_run_s": sum(r["wall_time_s"] for r in rows) / len(rows), "worker_peak_rss_mb": rss})
        r = results[-1]
        print(f"{n} worker(s), {r['cluster']} cluster: {r['runs']} runs of {a.system} ({a.stop:g} s each) in "
              f"{r['run_phase_s']:.1f} s, {r['runs_per_s']:.3f} runs/s ({60 * r['runs_per_s']:.1f} runs/min), "
              f"mean run {r['mean_run_s']:.2f} s, worker peak RSS {rss:.0f} MB")
        sys.stdout.flush()
    locals_ = [r for r in results if r["cluster"] == "local"]
    if len(locals_) > 1:
        base = locals_[0]["runs_per_s"]
        for r in locals_[1:]:
            print(f"throughput {r['workers']} / {locals_[0]['workers']} workers: {r['runs_per_s'] / base:.2f}")
    if a.scheduler and locals_:
        ext, loc = results[-1], locals_[-1]
        print(f"throughput external ({ext['workers']} workers) / local ({loc['workers']} workers): "
              f"{ext['runs_per_s'] / loc['runs_per_s']:.2f}")
    if a.json:
        Path(a.json).write_text(json.dumps(results, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
