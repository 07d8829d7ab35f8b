"""The orchestrator of two revisions side by side, on the same FMUs: does a change to the
engine slow the paper scenarios down?

``python -m benchmarks.engine_versions --baseline REV [--candidate REV] [--scenario NAME ...]
[--repeat N]`` extracts the engine (``fuzzycosim/``, ``orchestrator/``, ``systems/``, and the
``controllers/``/``fmus/`` it imports) of each revision from git into a temporary folder and
times, in a fresh process per run, the stepping of each scenario with the FMUs already built
in ``build/fmus`` (so the models cost the same under both engines; only the master
differs). Runs alternate between the two revisions; the table gives the median stepping
time of each and their ratio (candidate / baseline: 1.00 is no change). Initialization and
the first 50 base steps (the models' compiled kernels loading) are outside the timing. A
revision with the C stepping loop (``orchestrator/_stepper.c``) has it compiled into its
extracted package first; the table says which loop each revision ran.
Not a test: absolute times depend on the machine and its load, the paired ratio much less.
"""

from __future__ import annotations

import argparse
import io
import json
import logging
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

__all__ = ["extract_revision", "time_scenario", "main"]

logger = logging.getLogger(__name__)

ROOT = Path(__file__).resolve().parent.parent
#: the folders an engine needs, placed as an installation places them
TREES = ("fuzzycosim", "orchestrator", "systems", "controllers", "fmus")
DEFAULT_SCENARIOS = {"pendulum-ffb": 2.0, "twolink-ffb": 2.0, "car-fuzzy-ekf": 0.5, "coop-robots": 0.5}

_WORKER = r"""
import json, sys, time
from pathlib import Path
from fuzzycosim.app import design_overrides, ensure_design
from fuzzycosim.orchestrator.execution import Execution
from fuzzycosim.orchestrator.loader import load_system
name, stop, fmu_dir, build = sys.argv[1], float(sys.argv[2]), Path(sys.argv[3]), Path(sys.argv[4])
system = load_system(name)
design = getattr(getattr(system, "study", system), "design", None)  # older engines keep it on the system
overrides = design_overrides(ensure_design(system, build)) if design else {}
ex = Execution(system, fmu_dir, stop_time=stop, parameter_overrides=overrides)
ex.initialize()
warm = 50 * ex.step_size
ex.step_until(warm)
n0 = ex.step_index
t0 = time.perf_counter()
ex.step_until(stop)
wall = time.perf_counter() - t0
steps = ex.step_index - n0
ex.close()
import fuzzycosim.orchestrator.execution as e
print(json.dumps({"wall": wall, "steps": steps, "engine": e.__file__, "loop": getattr(ex, "stepping", "python")}))
"""


def extract_revision(rev: str, dest: Path) -> Path:
    """``git archive`` the engine folders of ``rev`` into ``dest/fuzzycosim`` (the layout an
    installation has: ``fuzzycosim.orchestrator`` in ``fuzzycosim/orchestrator``); return
    the folder to put on ``PYTHONPATH``."""
    data = subprocess.run(["git", "-C", str(ROOT), "archive", "--format=tar", rev, *TREES],
                          check=True, capture_output=True).stdout
    raw = dest / "raw"
    with tarfile.open(fileobj=io.BytesIO(data)) as tf:
        tf.extractall(raw, filter="data")
    pkg = dest / "site" / "fuzzycosim"
    pkg.parent.mkdir(parents=True)
    (raw / "fuzzycosim").rename(pkg)
    for top in TREES[1:]:
        if (raw / top).exists():
            (raw / top).rename(pkg / top)
    if (pkg / "orchestrator" / "_stepper.c").exists():
        _build_stepper(pkg / "orchestrator" / "_stepper.c", dest / "site", dest / "tmp")
    return dest / "site"


def _build_stepper(source: Path, site: Path, tmp: Path) -> None:
    """Compile a revision's C stepping loop into its extracted package, as ``pip install``
    does (the flags of ``setup.py``), so that the revision runs with it."""
    from setuptools import Distribution, Extension
    from setuptools.command.build_ext import build_ext

    ext = Extension("fuzzycosim.orchestrator._stepper", [str(source)],
                    extra_compile_args=["-O2", "-ffp-contract=off"] if os.name != "nt" else ["/fp:precise"])
    cmd = build_ext(Distribution({"ext_modules": [ext]}))
    cmd.build_lib, cmd.build_temp = str(site), str(tmp)
    cmd.ensure_finalized()
    cmd.run()


def time_scenario(site: Path, name: str, stop: float, fmu_dir: Path, build: Path) -> dict[str, float]:
    """One run of ``name`` to ``stop`` with the engine under ``site`` (a fresh process)."""
    env = {**os.environ, "PYTHONPATH": str(site)}
    out = subprocess.run([sys.executable, "-c", _WORKER, name, repr(stop), str(fmu_dir), str(build)],
                         capture_output=True, text=True, env=env, cwd=site)
    if out.returncode:
        last = (out.stderr.strip().splitlines() or ["no output"])[-1]
        raise RuntimeError(f"{name} with the engine under {site} failed: {last}")
    res = json.loads(out.stdout.strip().splitlines()[-1])
    if not str(res["engine"]).startswith(str(site)):
        raise RuntimeError(f"the run used the engine at {res['engine']}, not the one under {site}")
    return res


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--baseline", required=True, help="git revision of the engine to compare against")
    p.add_argument("--candidate", default="HEAD", help="git revision under test (default HEAD)")
    p.add_argument("--scenario", action="append", help="scenario name (repeatable; default: four paper systems)")
    p.add_argument("--stop", type=float, help="simulated seconds per run (default: per scenario)")
    p.add_argument("--repeat", type=int, default=5, help="runs per revision and scenario (median)")
    p.add_argument("--fmus", type=Path, default=ROOT / "build" / "fmus", help="built FMUs (both engines use them)")
    a = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    scenarios = {s: DEFAULT_SCENARIOS.get(s, 1.0) for s in a.scenario} if a.scenario else dict(DEFAULT_SCENARIOS)
    if not (a.fmus / "InvertedPendulum.fmu").exists():
        raise SystemExit(f"no FMUs in {a.fmus}: run 'fuzzycosim build' first")
    with tempfile.TemporaryDirectory(prefix="fcs_engines_") as tmp:
        sites = {rev: extract_revision(rev, Path(tmp) / f"rev{i}")
                 for i, rev in enumerate((a.baseline, a.candidate))}
        build = Path(tmp) / "build"
        rows = []
        for name, default_stop in scenarios.items():
            stop = a.stop or default_stop
            walls: dict[str, list[float]] = {rev: [] for rev in sites}
            loops: dict[str, str] = {}
            steps = 0
            for k in range(a.repeat):
                for rev in (sites if k % 2 == 0 else list(sites)[::-1]):  # alternate the order
                    r = time_scenario(sites[rev], name, stop, a.fmus, build)
                    walls[rev].append(r["wall"])
                    loops[rev] = str(r.get("loop", "python"))
                    steps = int(r["steps"])
            base, cand = (statistics.median(walls[rev]) for rev in (a.baseline, a.candidate))
            rows.append((name, steps, base, cand, loops[a.baseline], loops[a.candidate]))
            logger.info("%s: baseline %.3f s, candidate %.3f s", name, base, cand)
    print(f"engine {a.candidate} against {a.baseline}, same FMUs ({a.fmus}), medians of {a.repeat} paired runs")
    print(f"{'scenario':<16} {'steps':>7} {'baseline s':>11} {'candidate s':>12} {'us/step b':>10} "
          f"{'us/step c':>10} {'c / b':>6} {'loops b, c':>12}")
    for name, steps, base, cand, loop_b, loop_c in rows:
        print(f"{name:<16} {steps:>7} {base:>11.3f} {cand:>12.3f} {1e6 * base / steps:>10.1f} "
              f"{1e6 * cand / steps:>10.1f} {cand / base:>6.3f} {loop_b + ', ' + loop_c:>12}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
