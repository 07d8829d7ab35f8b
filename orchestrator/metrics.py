"""Scenario metrics computed from recorded signals (the same definitions serve sweeps)."""

from __future__ import annotations

import numpy as np

from .errors import SystemStructureError
from .structure import MetricSpec

__all__ = ["compute_metric", "compute_metrics", "evaluate_signal"]

_FUNCS = {"sin": np.sin, "cos": np.cos, "abs": np.abs, "sqrt": np.sqrt, "atan2": np.arctan2}


def evaluate_signal(expr: str, series: dict[str, np.ndarray], where: str) -> np.ndarray:
    """A recorded variable, or an arithmetic expression of recorded variables.

    ``expr`` may combine ``instance.variable`` names (``plant.pose[1]``) with numbers,
    ``+ - * / **``, unary minus and ``sin cos abs sqrt atan2``; e.g. the true
    longitudinal error ``cos(plant.pose[3])*(reference.qr[1]-plant.pose[1]) +
    sin(plant.pose[3])*(reference.qr[2]-plant.pose[2])``.

    Raises
    ------
    SystemStructureError
        Unknown variable or a construct outside that grammar.
    """
    import ast

    if expr in series:
        return series[expr]
    names = sorted((n for n in series if n != "time"), key=len, reverse=True)
    text, env = expr, {}
    for i, n in enumerate(names):
        if n in text:
            key = f"_v{i}"
            text = text.replace(n, key)
            env[key] = series[n]
    try:
        tree = ast.parse(text, mode="eval")
    except SyntaxError:
        raise SystemStructureError(f"{where}: {expr!r} is neither a recorded variable nor an expression") from None

    def ev(node: ast.AST) -> np.ndarray | float:
        if isinstance(node, ast.Expression):
            return ev(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)):
            return float(node.value)
        if isinstance(node, ast.Name) and node.id in env:
            return env[node.id]
        if isinstance(node, ast.BinOp) and isinstance(node.op, (ast.Add, ast.Sub, ast.Mult, ast.Div, ast.Pow)):
            a, b = ev(node.left), ev(node.right)
            return {ast.Add: np.add, ast.Sub: np.subtract, ast.Mult: np.multiply, ast.Div: np.divide,
                    ast.Pow: np.power}[type(node.op)](a, b)
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
            return -ev(node.operand)
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in _FUNCS:
            return _FUNCS[node.func.id](*(ev(a) for a in node.args))
        raise SystemStructureError(f"{where}: {expr!r}: unsupported or unknown term {ast.unparse(node)!r}")

    value = ev(tree)
    return np.broadcast_to(np.asarray(value, dtype=float), series["time"].shape)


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
    if spec.kind == "std":
        return float(np.std(v))
    if spec.kind == "settle":
        tw = time[w]
        above = np.flatnonzero(np.abs(v) >= float(spec.threshold))
        if above.size == 0:
            return float(tw[0])
        if above[-1] + 1 >= v.size:
            return float("inf")
        return float(tw[above[-1] + 1])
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
        values = evaluate_signal(s.variable, series, f"metric {s.name}")
        t = series["time"]
        lo = -np.inf if s.start is None else s.start
        hi = np.inf if s.end is None else s.end
        # a window that starts at (or after) the last sample of a shortened run would hold
        # at most that one sample: reported empty rather than as a one-sample value
        if t.size == 0 or lo > t[-1] + 1e-12 or (s.start is not None and hi > lo and lo >= t[-1] - 1e-12):
            out[s.name] = {"value": None, "unit": s.unit, "kind": s.kind, "variable": s.variable,
                           "window": [s.start, s.end], "description": s.description,
                           "note": "the metric's window lies beyond the end of the run"}
            continue
        out[s.name] = {
            "value": compute_metric(s, t, values),
            "unit": s.unit,
            "kind": s.kind,
            "variable": s.variable,
            "window": [s.start, s.end],
            "description": s.description,
        }
    return out
