"""Scenario metrics computed from recorded signals (the same definitions serve sweeps)."""

from __future__ import annotations

import numpy as np

from .errors import SystemStructureError
from .structure import MetricSpec

__all__ = ["compute_metric", "compute_metrics"]


def compute_metric(spec: MetricSpec, time: np.ndarray, values: np.ndarray) -> float:
    """Evaluate one metric.

    Parameters
    ----------
    spec : MetricSpec
        Kind, variable and window ``[start, end]`` (s; open ends take the whole run).
    time : ndarray, shape (n,)
        Sample times, s.
    values : ndarray, shape (n,)
        The variable.

    Returns
    -------
    float
        ``rms``: sqrt(mean(v^2)) over the window; ``max_abs``: max |v|;
        ``final_abs``: |v| at the last sample of the window; ``min``, ``max``.
    """
    lo = -np.inf if spec.start is None else spec.start
    hi = np.inf if spec.end is None else spec.end
    w = (time >= lo - 1e-12) & (time <= hi + 1e-12)
    if not np.any(w):
        raise SystemStructureError(
            f"metric {spec.name}: no samples in [{lo:g}, {hi:g}] s (run ended at {time[-1]:g} s)"
        )
    v = values[w]
    if spec.kind == "rms":
        return float(np.sqrt(np.mean(v * v)))
    if spec.kind == "max_abs":
        return float(np.max(np.abs(v)))
    if spec.kind == "final_abs":
        return float(abs(v[-1]))
    if spec.kind == "min":
        return float(np.min(v))
    if spec.kind == "max":
        return float(np.max(v))
    raise SystemStructureError(f"metric {spec.name}: unknown kind {spec.kind!r}")


def compute_metrics(
    specs: list[MetricSpec], series: dict[str, np.ndarray]
) -> dict[str, dict[str, float | str]]:
    """All metrics of a scenario: ``{name: {"value": v, "unit": u, "description": d}}``.

    A metric whose window starts after the end of the run (a shortened run) gets
    ``value: None`` and a note instead of failing the run.
    """
    out: dict[str, dict[str, float | str | None]] = {}
    for s in specs:
        if s.variable not in series:
            raise SystemStructureError(f"metric {s.name}: variable {s.variable!r} was not recorded")
        t = series["time"]
        lo = -np.inf if s.start is None else s.start
        if t.size == 0 or lo > t[-1] + 1e-12:
            out[s.name] = {"value": None, "unit": s.unit, "kind": s.kind, "variable": s.variable,
                           "window": [s.start, s.end], "description": s.description,
                           "note": "the metric's window lies beyond the end of the run"}
            continue
        out[s.name] = {
            "value": compute_metric(s, t, series[s.variable]),
            "unit": s.unit,
            "kind": s.kind,
            "variable": s.variable,
            "window": [s.start, s.end],
            "description": s.description,
        }
    return out
