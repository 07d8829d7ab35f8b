"""Robustness study: the arm scenarios with physical parameters drawn within +-15 %.

Seed 001 Example 2 assumes each dynamic parameter deviates by up to 15 % from its
nominal value. :func:`robustness_study` runs a scenario ``n`` times (sequentially; the
sweep command scales it out) with ``p1..p5``, ``Fv``, ``Fc``, ``Fs`` of the plant drawn
uniformly in ``[1 - d, 1 + d]`` times nominal, the controller's gains kept at their
nominal design, and reports the spread of the tracking metrics, among them the RMS
error of each joint over the second half of the run.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path
from typing import Any

import numpy as np

from fuzzycosim.fmus.two_link_arm.dynamics import ArmParams

__all__ = ["ARM_PARAMETERS", "draw_parameters", "robustness_study"]

logger = logging.getLogger(__name__)


def _nominal() -> dict[str, float]:
    a = ArmParams()
    out = {f"p{i + 1}": float(a.p[i]) for i in range(5)}
    for name in ("Fv", "Fc", "Fs"):
        for j in range(2):
            out[f"{name}[{j + 1}]"] = float(getattr(a, name)[j])
    return out


ARM_PARAMETERS = _nominal()


def draw_parameters(rng: np.random.Generator, deviation: float = 0.15) -> dict[str, float]:
    """Plant parameters drawn uniformly within ``+-deviation`` of nominal."""
    return {k: v * float(rng.uniform(1 - deviation, 1 + deviation)) for k, v in ARM_PARAMETERS.items()}


def robustness_study(
    system: str,
    out_dir: Path,
    n_runs: int = 20,
    deviation: float = 0.15,
    seed: int = 2026,
    stop: float = 10.0,
) -> dict[str, Any]:
    """Run the study; write ``out_dir/robustness.json`` and return it.

    Returns
    -------
    dict
        ``runs`` (parameters, status, metrics per run) and ``summary`` (min, median,
        max of each metric over the successful runs).
    """
    from fuzzycosim.app import run_system
    from fuzzycosim.orchestrator.errors import OrchestratorError
    from fuzzycosim.orchestrator.plots import read_results_csv

    rng = np.random.default_rng(seed)
    runs = []
    for i in range(n_runs):
        params = draw_parameters(rng, deviation)
        # keep the mass matrix positive definite for every draw: p1 p2 > p3^2 holds with margin
        sets = {f"plant.{k}": v for k, v in params.items()}
        run_dir = out_dir / f"run{i:03d}"
        try:
            info = run_system(system, out_dir=run_dir, stop=stop, progress=False, sets=sets)
            metrics = {k: m["value"] for k, m in info["metrics"].items()}
            data = read_results_csv(run_dir / "results.csv")
            half = data["time"] >= stop / 2
            for j in (1, 2):
                e = data[f"controller.e[{j}]"][half]
                metrics[f"rms_error_q{j}_second_half"] = float(np.sqrt(np.mean(e * e)))
            runs.append({"run": i, "parameters": params, "status": "ok", "metrics": metrics})
        except OrchestratorError as exc:
            runs.append({"run": i, "parameters": params, "status": "failed", "error": str(exc)})
        logger.info("robustness run %d/%d: %s", i + 1, n_runs, runs[-1]["status"])
    ok = [r for r in runs if r["status"] == "ok"]
    summary: dict[str, dict[str, float]] = {}
    if ok:
        for key in ok[0]["metrics"]:
            vals = np.array([r["metrics"][key] for r in ok if r["metrics"][key] is not None], dtype=float)
            if vals.size:
                summary[key] = {"min": float(vals.min()), "median": float(np.median(vals)),
                                "max": float(vals.max())}
    result = {"system": system, "n_runs": n_runs, "deviation": deviation, "seed": seed, "stop": stop,
              "succeeded": len(ok), "runs": runs, "summary": summary}
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "robustness.json").write_text(json.dumps(result, indent=2) + "\n")
    return result
