"""``python -m benchmarks.model_profile``: where a scenario's time goes, per component.

For each scenario the models are stepped as :mod:`benchmarks.direct` steps them (no FMI,
no master) with every slave's ``step`` (the model: its equations, kernel calls included)
timed inside its ``do_step`` (the model plus the slave's shell: state and input checks,
the stop request). Per component it prints microseconds per FMU step of ``do_step`` and
of ``step``, and per scenario the models' microseconds per base step next to the whole
co-simulation's (our orchestrator with the FMUs, the same run length), so that the rest,
``ours - models``, is the FMI crossing and the master. It also times numba's call of a
compiled function with 1, 3 and 12 array arguments (what each kernel call costs before
any arithmetic). Not a test: absolute times depend on the machine and its load.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

__all__ = ["main", "profile_scenario", "dispatch_cost"]

ROOT = Path(__file__).resolve().parent.parent
DEFAULT = {"pendulum-ffb": 2.0, "twolink-fb": 2.0, "coop-robots": 1.0, "car-fuzzy-ekf": 1.0}


def _timed_steps(run) -> dict[str, list[float]]:  # noqa: ANN001
    """Wrap each slave's ``step`` with a clock; return the per-component list of durations."""
    spent: dict[str, list[float]] = {}
    for name, sl in run.slaves.items():
        inner = sl.step
        box = spent.setdefault(name, [0.0])

        def step(t: float, h: float, inner=inner, box=box) -> None:  # noqa: ANN001
            t0 = time.perf_counter()
            try:
                inner(t, h)
            finally:
                box[0] += time.perf_counter() - t0

        sl.step = step
    return spent


def profile_scenario(name: str, stop: float, build: Path) -> dict[str, object]:
    """Per-component model costs of ``name`` over ``stop`` s and the co-simulation's total."""
    from benchmarks.direct import DirectRun
    from fuzzycosim.app import design_overrides, ensure_design
    from fuzzycosim.orchestrator.execution import Execution
    from fuzzycosim.orchestrator.loader import load_system

    system = load_system(name)
    ov = design_overrides(ensure_design(system, build)) if system.study.design else {}
    DirectRun(system, build / "fmus", ov, 50 * system.step_size).run()  # the kernels loaded, untimed
    run = DirectRun(system, build / "fmus", ov, stop)
    spent = _timed_steps(run)
    run.run()
    n = run.n_steps
    comps = {}
    for comp, c in system.components.items():
        steps = n // c.decimation
        comps[comp] = {"fmu": c.fmu, "steps": steps, "do_step_us": 1e6 * run.model_times[comp] / steps,
                       "step_us": 1e6 * spent[comp][0] / steps}
    ex = Execution(system, build / "fmus", stop_time=stop, parameter_overrides=ov)
    ex.initialize()
    warm = 50
    ex.step_until(ex.start_time + warm * ex.step_size)
    t0 = time.perf_counter()
    ex.step_until(stop)
    wall = time.perf_counter() - t0
    ours_us = 1e6 * wall / (ex.step_index - warm)
    loop = ex.stepping
    ex.close()
    return {"name": name, "base_steps": n, "models_us": 1e6 * run.model_time / n, "ours_us": ours_us,
            "loop": loop, "components": comps}


def dispatch_cost(repeat: int = 200_000) -> dict[int, float]:
    """Microseconds per call of an empty compiled function with 1, 3 and 12 array arguments."""
    import numba

    @numba.njit
    def f1(a):  # noqa: ANN001, ANN202
        return 0.0

    @numba.njit
    def f3(a, b, c):  # noqa: ANN001, ANN202
        return 0.0

    @numba.njit
    def f12(a, b, c, d, e, f, g, h, i, j, k, m):  # noqa: ANN001, ANN202
        return 0.0

    arrs = [np.zeros(3) for _ in range(12)]
    out = {}
    for n, fn in ((1, f1), (3, f3), (12, f12)):
        args = arrs[:n]
        fn(*args)
        t0 = time.perf_counter()
        for _ in range(repeat):
            fn(*args)
        out[n] = 1e6 * (time.perf_counter() - t0) / repeat
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks.model_profile", description=__doc__.splitlines()[0])
    p.add_argument("--systems", nargs="*", default=list(DEFAULT))
    p.add_argument("--stop", type=float, help="simulated seconds (default: per scenario)")
    p.add_argument("--repeat", type=int, default=3, help="runs per scenario (the median run is shown)")
    a = p.parse_args(argv)
    build = ROOT / "build"
    from fuzzycosim.app import ensure_built

    ensure_built(build / "fmus")
    for name in a.systems:
        stop = a.stop or DEFAULT.get(name, 1.0)
        runs = [profile_scenario(name, stop, build) for _ in range(a.repeat)]
        ratio = statistics.median(x["ours_us"] / x["models_us"] for x in runs)
        r = sorted(runs, key=lambda x: x["models_us"])[len(runs) // 2]  # the components of the median run
        print(f"{name}: {r['base_steps']} base steps; per base step (median run): models {r['models_us']:.1f} us, "
              f"ours {r['ours_us']:.1f} us ({r['loop']} loop); ours / models {ratio:.2f} (median of the runs' "
              f"ratios; above 1: the FMI crossing and the master)")
        print(f"   {'component':<12} {'FMU':<24} {'steps':>7} {'do_step us':>10} {'step us':>8} {'shell us':>8}")
        for comp, c in r["components"].items():
            print(f"   {comp:<12} {c['fmu']:<24} {c['steps']:>7} {c['do_step_us']:>10.2f} {c['step_us']:>8.2f} "
                  f"{c['do_step_us'] - c['step_us']:>8.2f}")
    cost = dispatch_cost()
    print("numba call of an empty compiled function: " + ", ".join(f"{n} arrays {us:.2f} us" for n, us in cost.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
