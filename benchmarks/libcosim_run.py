"""Run an ``.ssp`` in libcosim (``libcosimpy``) and record outputs at every base step.

libcosim unloads FMU libraries when its execution ends, which must not happen in a
process that keeps pythonfmu FMUs loaded (see ``orchestrator.fmu.load_image``); the
run therefore happens in a child process: ``python -m benchmarks.libcosim_run SSP OUT.npz
--stop T --var instance.variable ...``.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

__all__ = ["run_libcosim", "run_libcosim_subprocess"]


def run_libcosim(
    ssp: Path, stop: float, variables: list[str], scenario: Path | None = None
) -> dict[str, np.ndarray]:
    """Run in this process; return ``{"time": ..., var: ...}`` sampled after every base step."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    from orchestrator.ssp import safe_extract

    log_output_level(CosimLogLevel.ERROR)
    work = Path(tempfile.mkdtemp(prefix="fcs_libcosim_"))
    safe_extract(ssp, work)
    ex = CosimExecution.from_ssp_file(str(work))
    obs = CosimObserver.create_last_value()
    ex.add_observer(observer=obs)
    if scenario is not None:
        from libcosimpy.CosimManipulator import CosimManipulator

        manip = CosimManipulator.create_scenario_manager()
        ex.add_manipulator(manipulator=manip)
        if not ex.load_scenario(manip, str(scenario)):
            raise RuntimeError(f"libcosim could not load scenario {scenario}")
    idx = {s.name.decode(): s.index for s in ex.slave_infos()}
    refs: list[tuple[int, int]] = []
    for v in variables:
        inst, _, name = v.partition(".")
        descs = {d.name.decode(): d for d in ex.slave_variables(idx[inst])}
        d = descs[name]
        assert d.type == CosimVariableType.REAL.value
        refs.append((idx[inst], d.reference))
    # base step from the SSD
    from orchestrator.ssp import read_ssd

    system = read_ssd(work / "SystemStructure.ssd")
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
        for j, (si, vr) in enumerate(refs):
            out[k, j + 1] = obs.last_real_values(slave_index=si, variable_references=[vr])[0]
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

    from orchestrator.ssp import safe_extract

    log_output_level(CosimLogLevel.ERROR)
    work = Path(tempfile.mkdtemp(prefix="fcs_libcosim_"))
    safe_extract(ssp, work)
    ex = CosimExecution.from_ssp_file(str(work))
    t0 = time.perf_counter()
    if not ex.simulate_until(target_time=round(stop * 1e9)):
        raise RuntimeError(f"libcosim failed: {ex.status()}")
    return time.perf_counter() - t0


def run_libcosim_subprocess(
    ssp: Path, stop: float, variables: list[str], timeout: float = 600.0, scenario: Path | None = None
) -> dict[str, np.ndarray]:
    """Run :func:`run_libcosim` in a child process and load its results."""
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "libcosim.npz"
        cmd = [sys.executable, "-m", "benchmarks.libcosim_run", str(ssp), str(out), "--stop", repr(stop)]
        for v in variables:
            cmd += ["--var", v]
        if scenario is not None:
            cmd += ["--scenario", str(scenario)]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout,
                              cwd=str(Path(__file__).resolve().parent.parent))
        if proc.returncode != 0:
            raise RuntimeError(f"libcosim run failed: {proc.stderr.strip().splitlines()[-5:]}")
        data = np.load(out)
        return {k: data[k] for k in data.files}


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
