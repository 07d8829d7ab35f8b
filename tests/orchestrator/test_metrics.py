"""Scenario metrics on synthetic signals: every kind, expressions, windows beyond the run."""

from __future__ import annotations

import numpy as np
import pytest

from fuzzycosim.orchestrator.errors import SystemStructureError
from fuzzycosim.orchestrator.metrics import compute_metrics, evaluate_signal
from fuzzycosim.orchestrator.structure import MetricSpec


@pytest.fixture
def series() -> dict[str, np.ndarray]:
    t = np.linspace(0.0, 10.0, 1001)
    return {"time": t, "a.x": np.sin(t), "a.y": np.exp(-t), "b.z[1]": 2.0 * np.ones_like(t)}


def _value(series, **kw):  # noqa: ANN001, ANN003, ANN202
    spec = MetricSpec(name="m", **kw)
    return compute_metrics([spec], series)["m"]["value"]


def test_every_kind(series) -> None:  # noqa: ANN001
    t, x = series["time"], series["a.x"]
    w = t >= 5.0
    assert _value(series, kind="rms", variable="a.x", start=5.0) == pytest.approx(np.sqrt(np.mean(x[w] ** 2)))
    assert _value(series, kind="max_abs", variable="a.x") == pytest.approx(np.max(np.abs(x)))
    assert _value(series, kind="final_abs", variable="a.x") == pytest.approx(abs(np.sin(10.0)))
    assert _value(series, kind="std", variable="a.x", start=2.0, end=4.0) == pytest.approx(
        np.std(x[(t >= 2.0 - 1e-12) & (t <= 4.0 + 1e-12)]))
    assert _value(series, kind="min", variable="a.x") == pytest.approx(np.min(x))
    assert _value(series, kind="max", variable="a.y") == pytest.approx(1.0)
    # exp(-t) < 0.1 from t = ln 10 = 2.3026 on: first sample after the last one above
    assert _value(series, kind="settle", variable="a.y", threshold=0.1) == pytest.approx(2.31)
    assert _value(series, kind="settle", variable="a.x", threshold=0.5) == np.inf  # never settles


def test_expressions_of_recorded_signals(series) -> None:  # noqa: ANN001
    v = evaluate_signal("sqrt(a.x**2 + (b.z[1] - 2)**2) * -1", series, "test")
    np.testing.assert_allclose(v, -np.abs(series["a.x"]))
    with pytest.raises(SystemStructureError, match="unknown term"):
        evaluate_signal("a.x + c.w", series, "test")
    with pytest.raises(SystemStructureError, match="neither a recorded variable nor an expression"):
        evaluate_signal("a.x +", series, "test")


def test_windows_beyond_a_shortened_run_are_empty(series) -> None:  # noqa: ANN001
    out = compute_metrics([MetricSpec(name="late", kind="rms", variable="a.x", start=15.0, end=20.0),
                           MetricSpec(name="at_end", kind="rms", variable="a.x", start=10.0, end=20.0),
                           MetricSpec(name="ok", kind="rms", variable="a.x", start=9.0, end=20.0)], series)
    assert out["late"]["value"] is None and "beyond the end" in out["late"]["note"]
    assert out["at_end"]["value"] is None  # would hold the last sample only
    assert out["ok"]["value"] == pytest.approx(np.sqrt(np.mean(series["a.x"][series["time"] >= 9.0 - 1e-12] ** 2)))
