"""PNG figures of a run, as the scenario declares them (matplotlib, no screen needed)."""

from __future__ import annotations

import csv
import logging
from pathlib import Path

import numpy as np

from .errors import SystemStructureError
from .safeio import open_new
from .structure import PlotSpec

__all__ = ["plot_run", "read_results_csv"]

logger = logging.getLogger(__name__)


def read_results_csv(path: Path) -> dict[str, np.ndarray]:
    """Read a ``results.csv`` written by the recorder into ``{column: array}``, shape (n,)
    each: floats, or the texts (object array) of a String column."""
    with open(path, encoding="utf-8", newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader)
        rows = [r for r in reader if r]
    out: dict[str, np.ndarray] = {}
    for j, h in enumerate(header):
        cells = [r[j] for r in rows]
        try:
            out[h] = np.array([float(x) for x in cells], dtype=float)
        except ValueError:
            out[h] = np.array(cells, dtype=object)
    return out


def _rms(t: np.ndarray, y: np.ndarray, window: list[float] | None) -> float | None:
    if not window:
        return None
    sel = (t >= window[0]) & (t <= window[1])
    return float(np.sqrt(np.mean(y[sel] ** 2))) if sel.any() else None


def _label(text: str, t: np.ndarray, y: np.ndarray, window: list[float] | None,
           ref: tuple[str, float | None] | None = None) -> str:
    """``text (RMS over [a, b] s: r)``, r to 4 significant digits; with ``ref = (name, rms)``
    also the relative difference to that curve's RMS (``+0.45 % vs name``)."""
    rms = _rms(t, y, window)
    if rms is None or not window:
        return text
    ratio = f", {100 * (rms / ref[1] - 1):+.2g} % vs {ref[0]}" if ref is not None and ref[1] else ""
    return f"{text} (RMS over [{window[0]:g}, {window[1]:g}] s: {rms:.4g}{ratio})"


def plot_run(
    specs: list[PlotSpec],
    series: dict[str, np.ndarray],
    out_dir: Path,
    system_name: str,
    compare: dict[str, dict[str, np.ndarray]] | None = None,
) -> list[Path]:
    """Write every declared figure to ``out_dir``; return the files written.

    Parameters
    ----------
    specs : list of PlotSpec
        Figures of the scenario.
    series : dict
        ``{"time": t, "instance.variable": values}`` of this run.
    compare : dict, optional
        ``{system_name: series}`` of the runs named by ``compare_with``.

    A panel may set ``xlim: [a, b]`` (a zoomed time window, y range fitted to it) and
    ``rms_window: [a, b]`` (the RMS of every curve over that window in its legend, 4
    significant digits) and ``aspect: equal`` (one unit of x as long as one of y: a path in
    the plane). In a comparison figure (``compare_with``) both runs' curves are labelled
    ``<system>: <variable>``, the other run's RMS also relative to this run's (``+0.45 % vs <system>``).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    t = series["time"]
    for spec in specs:
        n = max(1, len(spec.panels))
        zoomed = any(p.get("xlim") for p in spec.panels)  # a zoomed panel has its own time axis
        fig, axes = plt.subplots(n, 1, figsize=(8, 2.6 * n + 0.6), sharex=not zoomed, squeeze=False)
        for ax, panel in zip(axes[:, 0], spec.panels, strict=False):
            for s in panel.get("series", []):
                var = s["var"]
                if var not in series:
                    plt.close(fig)
                    raise SystemStructureError(f"plot {spec.file}: {var!r} was not recorded")
                xs = series[s["x"]] if "x" in s else t
                text = f"{system_name}: {var.split('.')[-1]}" if spec.compare_with else s.get("label", var)
                ax.plot(xs, series[var], s.get("style", "-"), lw=1.2,
                        label=_label(text, t, series[var], panel.get("rms_window")))
            if spec.compare_with:
                other = (compare or {}).get(spec.compare_with)
                if other is None:
                    plt.close(fig)
                    raise SystemStructureError(
                        f"plot {spec.file}: results of {spec.compare_with} are missing"
                    )
                for s in panel.get("series", []):
                    if s["var"] in other:
                        xs = other[s["x"]] if "x" in s and s["x"] in other else other["time"]
                        window = panel.get("rms_window")
                        own = (system_name, _rms(t, series[s["var"]], window))
                        ax.plot(xs, other[s["var"]], "--", lw=1.2,
                                label=_label(f"{spec.compare_with}: {s['var'].split('.')[-1]}", other["time"],
                                             other[s["var"]], window, own))
            if panel.get("xlim"):
                a, b = (float(v) for v in panel["xlim"])
                ax.set_xlim(a, b)
                lines = [(ln.get_xdata(), ln.get_ydata()) for ln in ax.get_lines()]
                inside = [np.asarray(y)[(np.asarray(x) >= a) & (np.asarray(x) <= b)] for x, y in lines]
                inside = [v for v in inside if v.size]
                if inside:
                    lo, hi = min(v.min() for v in inside), max(v.max() for v in inside)
                    pad = 0.05 * (hi - lo or 1.0)
                    ax.set_ylim(lo - pad, hi + pad)
            if panel.get("aspect") == "equal":
                ax.set_aspect("equal", adjustable="datalim")
            ax.set_ylabel(panel.get("ylabel", ""))
            ax.grid(True, alpha=0.3)
            ax.legend(loc="best", fontsize=8)
        for ax, panel in zip(axes[:, 0], spec.panels, strict=False):
            if zoomed or ax is axes[-1, 0]:
                ax.set_xlabel(panel.get("xlabel", "time (s)"))
        fig.suptitle(spec.title or system_name, fontsize=11)
        fig.tight_layout()
        path = out_dir / spec.file
        with open_new(path) as fh:  # a link planted at the figure's name is replaced, not followed
            fig.savefig(fh, dpi=110, format=path.suffix.lstrip(".").lower() or "png")
        plt.close(fig)
        written.append(path)
        logger.info("wrote %s", path)
    return written
