"""Run an ``.ssp`` in libcosim (``libcosimpy``) and record outputs at every base step.

libcosim runs in this process, beside our orchestrator and the same FMUs: it loads
the FMU libraries itself, calls them from its worker threads and unloads them when its
execution is destroyed. ``python -m benchmarks.libcosim_run SSP OUT.npz --stop T --var
instance.variable ...`` does the same from the command line.
"""

from __future__ import annotations

import argparse
import contextlib
import gc
import shutil
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np

__all__ = ["run_libcosim", "time_libcosim"]


@contextlib.contextmanager
def _unpacked(ssp: Path) -> Iterator[Path]:
    """The ``.ssp`` extracted into a temporary folder, removed after the execution is gone."""
    from fuzzycosim.orchestrator.ssp import safe_extract

    work = Path(tempfile.mkdtemp(prefix="fcs_libcosim_"))
    try:
        safe_extract(ssp, work)
        yield work
    finally:
        gc.collect()  # destroys the execution (and unloads its FMUs) before its files go
        shutil.rmtree(work, ignore_errors=True)


def run_libcosim(
    ssp: Path, stop: float, variables: list[str], scenario: Path | None = None
) -> dict[str, np.ndarray]:
    """Run in this process; return ``{"time": ..., var: ...}`` sampled after every base step
    (Real, Integer and Boolean variables; Boolean as 0.0/1.0)."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    from fuzzycosim.orchestrator.ssp import read_ssd

    log_output_level(CosimLogLevel.ERROR)
    with _unpacked(ssp) as work:
        ex = CosimExecution.from_ssp_file(str(work))
        try:
            return _record(ex, CosimObserver, read_ssd(work / "SystemStructure.ssd"), stop, variables, scenario)
        finally:
            del ex


def _record(ex, observer_cls, system, stop: float, variables: list[str],  # noqa: ANN001
            scenario: Path | None) -> dict[str, np.ndarray]:
    from libcosimpy.CosimEnums import CosimVariableType

    obs = observer_cls.create_last_value()
    ex.add_observer(observer=obs)
    if scenario is not None:
        from libcosimpy.CosimManipulator import CosimManipulator

        manip = CosimManipulator.create_scenario_manager()
        ex.add_manipulator(manipulator=manip)
        if not ex.load_scenario(manip, str(scenario)):
            raise RuntimeError(f"libcosim could not load scenario {scenario}")
    idx = {s.name.decode(): s.index for s in ex.slave_infos()}
    getters = {CosimVariableType.REAL.value: obs.last_real_values,
               CosimVariableType.INTEGER.value: obs.last_integer_values,
               CosimVariableType.BOOLEAN.value: obs.last_boolean_values}
    refs: list[tuple[int, int, object]] = []
    for v in variables:
        inst, _, name = v.partition(".")
        descs = {d.name.decode(): d for d in ex.slave_variables(idx[inst])}
        d = descs[name]
        if d.type not in getters:
            raise ValueError(f"{v}: variables of libcosim type {d.type} are not sampled (Real, Integer, Boolean)")
        refs.append((idx[inst], d.reference, getters[d.type]))
    n = round(stop / system.step_size)
    out = np.zeros((n + 1, len(variables) + 1))
    t0 = time.perf_counter()
    # libcosim initializes on the first step; sample initial values after a zero-length start
    for k in range(n + 1):
        if k > 0 and not ex.step(step_count=1):
            raise RuntimeError(f"libcosim step {k} failed: {ex.status()}")
        if k == 0:
            # values before any step are not observable through the observer; use the
            # first step's inputs instead: record after stepping from k = 1 on
            continue
        for j, (si, vr, get) in enumerate(refs):
            out[k, j + 1] = float(get(slave_index=si, variable_references=[vr])[0])
        out[k, 0] = k * system.step_size
    wall = time.perf_counter() - t0
    res = {"time": out[1:, 0], "wall_time": np.array(wall)}
    for j, v in enumerate(variables):
        res[v] = out[1:, j + 1]
    return res


def time_libcosim(ssp: Path, stop: float) -> float:
    """Wall time of ``simulate_until(stop)`` in libcosim (no observation from Python), s."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel.ERROR)
    with _unpacked(ssp) as work:
        ex = CosimExecution.from_ssp_file(str(work))
        t0 = time.perf_counter()
        ok = ex.simulate_until(target_time=round(stop * 1e9))
        wall = time.perf_counter() - t0
        status = ex.status()
        del ex
    if not ok:
        raise RuntimeError(f"libcosim failed: {status}")
    return wall


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("ssp")
    p.add_argument("out")
    p.add_argument("--stop", type=float, required=True)
    p.add_argument("--var", action="append", default=[])
    p.add_argument("--scenario")
    p.add_argument("--time-only", action="store_true", help="only time simulate_until")
    a = p.parse_args()
    if a.time_only:
        np.savez(a.out, wall_time=np.array(time_libcosim(Path(a.ssp), a.stop)))
        return
    res = run_libcosim(Path(a.ssp), a.stop, a.var, Path(a.scenario) if a.scenario else None)
    np.savez(a.out, **res)


if __name__ == "__main__":
    main()
