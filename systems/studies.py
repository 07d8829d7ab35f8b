"""Tables the README quotes, written by code: study summaries and design figures.

``python -m fuzzycosim.systems.studies`` writes

* ``docs/studies/<study>.md`` and ``docs/img/<study>-ratio.png`` from the committed
  ``docs/studies/<study>.csv`` (the result table of a sweep, copied there with
  ``--import-sweep STUDY RUN_DIR``): per metric the distribution over the sampled points
  of the ratio FFB / FB at the same point and the fraction of points where FFB leaves the
  smaller error;
* ``docs/studies/<table>.md`` from the metrics of single runs kept with
  ``--import-run SYSTEM RUN_DIR`` (``RUN_TABLES``);
* ``docs/studies/designs.md``: the gains of the design recipes and the bound of
  Theorem 3 (:func:`design_rows`), recomputed from the code.

``tests/systems/test_studies.py`` fails when a committed table differs from what these
functions produce (the study tables exactly, from the committed rows; the design table
within the tolerance printed in it).
"""

from __future__ import annotations

import argparse
import csv
import logging
import math
import shutil
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["RUN_TABLES", "STUDIES", "RunTable", "Study", "design_rows", "format_design_table",
           "format_ratio_table", "format_run_table", "import_run", "ratio_rows", "read_rows", "run_table_rows",
           "write_all"]

logger = logging.getLogger(__name__)

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs" / "studies"
IMG = ROOT / "docs" / "img"


@dataclass(frozen=True)
class Study:
    """A comparison study: the systems compared point by point and the metrics.

    Attributes
    ----------
    name : str
        File stem under ``docs/studies`` (and of its sweep spec under ``systems/sweeps``).
    ffb, fb : str
        The system whose error is the numerator / the denominator of the ratio.
    metrics : tuple of (str, str)
        ``(column, label)`` of each error metric.
    title : str
        Heading of the table.
    """

    name: str
    ffb: str
    fb: str
    metrics: tuple[tuple[str, str], ...]
    title: str


STUDIES = {
    "pendulum-ffb-fb": Study("pendulum-ffb-fb", "pendulum-ffb", "pendulum-fb",
                             (("rms_e_10_20", "RMS e over [10, 20] s"), ("rms_e_15_20", "RMS e over [15, 20] s")),
                             "Seed 001 Fig. 4, FFB / FB over the guessed values of Example 1"),
    "arm-robustness": Study("arm-robustness", "twolink-ffb", "twolink-fb",
                            (("rms_e1_5_10", "RMS e1 over [5, 10] s"), ("rms_e2_5_10", "RMS e2 over [5, 10] s")),
                            "Seed 001 Fig. 9, FFB / FB with the arm's parameters within +-15 %"),
}


def read_rows(path: Path) -> list[dict[str, str]]:
    """Rows of a sweep's ``results.csv`` (strings, as written)."""
    with Path(path).open(newline="") as fh:
        return list(csv.DictReader(fh))


def _value(row: dict[str, str], key: str) -> float:
    text = row.get(key, "")
    try:
        return float(text)
    except ValueError:
        return math.nan


def ratio_rows(study: Study, rows: Sequence[dict[str, str]]) -> list[dict[str, Any]]:
    """Per metric: points, finished pairs, ratio FFB / FB median [10 %, 90 %] [min, max], FFB wins.

    Parameters
    ----------
    study : Study
    rows : sequence of dict
        Sweep rows (``system``, ``point``, ``status`` and the metric columns).

    Returns
    -------
    list of dict
        One row per metric, values as formatted strings.
    """
    by: dict[str, dict[int, dict[str, str]]] = {study.ffb: {}, study.fb: {}}
    for r in rows:
        if r["system"] in by:
            by[r["system"]][int(r["point"])] = r
    points = sorted(set(by[study.ffb]) & set(by[study.fb]))
    out = []
    for col, label in study.metrics:
        ratios = []
        for p in points:
            a, b = by[study.ffb][p], by[study.fb][p]
            if a["status"] == b["status"] == "ok":
                x, y = _value(a, col), _value(b, col)
                if math.isfinite(x) and math.isfinite(y) and y > 0:
                    ratios.append(x / y)
        r = np.array(ratios)
        q = np.quantile(r, [0.0, 0.1, 0.5, 0.9, 1.0]) if r.size else [math.nan] * 5
        out.append({
            "metric": label,
            "pairs": f"{r.size} of {len(points)}",
            "median FFB / FB": f"{q[2]:.3f}",
            "10 % .. 90 %": f"{q[1]:.3f} .. {q[3]:.3f}",
            "min .. max": f"{q[0]:.3f} .. {q[4]:.3f}",
            "FFB smaller": f"{int((r < 1).sum())} of {r.size} ({100.0 * (r < 1).mean():.0f} %)" if r.size else "-",
        })
    return out


def format_ratio_table(study: Study, rows: list[dict[str, Any]]) -> str:
    """Markdown table of :func:`ratio_rows`, with its heading and how it was made."""
    keys = list(rows[0])
    lines = [f"<!-- written by python -m fuzzycosim.systems.studies from docs/studies/{study.name}.csv -->",
             f"**{study.title}** (bundled sweep `{study.name}`)", "",
             "| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(str(r[k]) for k in keys) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def plot_ratios(study: Study, rows: Sequence[dict[str, str]], path: Path) -> Path:
    """Histogram of FFB / FB per metric (log axis), the parity line marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    by: dict[str, dict[int, dict[str, str]]] = {study.ffb: {}, study.fb: {}}
    for r in rows:
        if r["system"] in by and r["status"] == "ok":
            by[r["system"]][int(r["point"])] = r
    points = sorted(set(by[study.ffb]) & set(by[study.fb]))
    fig, axes = plt.subplots(1, len(study.metrics), figsize=(4.2 * len(study.metrics), 3.2), squeeze=False)
    for ax, (col, label) in zip(axes[0], study.metrics, strict=True):
        r = np.array([_value(by[study.ffb][p], col) / _value(by[study.fb][p], col) for p in points])
        r = r[np.isfinite(r) & (r > 0)]
        bins = np.geomspace(max(r.min(), 1e-3) * 0.95, r.max() * 1.05, 25) if r.size else 10
        ax.hist(r, bins=bins, color="tab:blue", alpha=0.8)
        ax.axvline(1.0, color="k", ls="--", lw=1)
        ax.set_xscale("log")
        ax.set_xlabel(f"FFB / FB, {label}")
        ax.set_ylabel("points")
        ax.set_title(f"FFB smaller at {int((r < 1).sum())} of {r.size}", fontsize=9)
    fig.suptitle(study.title, fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


@dataclass(frozen=True)
class RunTable:
    """A table of closed-loop metrics of single runs (one row per system).

    Attributes
    ----------
    name : str
        File stem under ``docs/studies``; the runs' metrics are ``docs/studies/runs/<system>.json``.
    systems : tuple of (str, str)
        ``(system, row label)``.
    columns : tuple of (str, tuple of str, str)
        ``(heading, metric names, format)``; several metrics join with ", ".
    title : str
    """

    name: str
    systems: tuple[tuple[str, str], ...]
    columns: tuple[tuple[str, tuple[str, ...], str], ...]
    title: str


RUN_TABLES = {
    "car-c5": RunTable(
        "car-c5", (("car-fuzzy-ekf-c5", "fuzzy + EKF"), ("car-fuzzy-noekf-c5", "fuzzy + dead reckoning")),
        (("true RMS ex, ey over [0, 8] s (m)", ("true_rms_ex_0_8", "true_rms_ey_0_8"), ".3g"),
         ("true RMS ex, ey over [15, 20] s (m)", ("true_rms_ex_steady", "true_rms_ey_steady"), ".2g"),
         ("below 0.2 m from (s)", ("settling_time_0p2",), ".3f"),
         ("std p̂1 over [5, 20] s", ("p_hat1_std_5_20",), ".3f"),
         ("peak τr (N m)", ("max_abs_tau_r",), ".2g")),
        "Seed 002 at the printed C = 5 I (sensor noise seed 11, base step 1e-5 s)"),
}


def run_table_rows(table: RunTable) -> list[dict[str, str]]:
    """Rows of a :class:`RunTable` from the committed metrics ``docs/studies/runs/<system>.json``."""
    import json

    out = []
    for system, label in table.systems:
        metrics = json.loads((DOCS / "runs" / f"{system}.json").read_text())["metrics"]
        row = {"case": label}
        for head, names, fmt in table.columns:
            row[head] = ", ".join(format(float(metrics[n]["value"]), fmt) for n in names)
        out.append(row)
    return out


def format_run_table(table: RunTable, rows: list[dict[str, str]]) -> str:
    """Markdown of :func:`run_table_rows`."""
    keys = list(rows[0])
    lines = [f"<!-- written by python -m fuzzycosim.systems.studies from docs/studies/runs/*.json ({table.name}) -->",
             f"**{table.title}**", "", "| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(r[k] for k in keys) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def import_run(system: str, run_dir: Path) -> Path:
    """Keep a run's system, versions, step and metrics as ``docs/studies/runs/<system>.json``."""
    import json

    info = json.loads((Path(run_dir) / "run.json").read_text())
    if info.get("system") != system:
        raise ValueError(f"{run_dir} holds a run of {info.get('system')!r}, not {system!r}")
    keep = {k: info[k] for k in ("system", "versions", "step_size", "stop_time", "wall_time_s", "status", "metrics")
            if k in info}
    path = DOCS / "runs" / f"{system}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(keep, indent=2, sort_keys=True) + "\n")
    return path


def design_rows() -> list[dict[str, str]]:
    """Design figures the README quotes, recomputed: pendulum, cooperative robots, Theorem 3.

    Each row: ``quantity``, ``value`` (formatted), ``tolerance`` (absolute, for the test).
    """
    from fuzzycosim.orchestrator.loader import load_system
    from fuzzycosim.orchestrator.structure import evaluate_number
    from fuzzycosim.systems.designs import coop_motion_force, pendulum_hinf, theorem3_wa_bound

    rows: list[dict[str, str]] = []

    def add(q: str, v: float, tol: float, fmt: str = ".3f") -> None:
        rows.append({"quantity": q, "value": format(v, fmt), "tolerance": format(tol, "g")})

    def numbers(d: dict[str, Any], where: str) -> dict[str, float]:
        return {k: evaluate_number(v, where) for k, v in d.items() if k not in ("recipe", "component", "plant")}

    pend = load_system("pendulum-ffb")
    spec = numbers(pend.study.design, "pendulum-ffb design")
    plant = numbers(pend.components["plant"].parameters, "pendulum-ffb plant")
    rep = pendulum_hinf(spec, plant)["report"]
    add("pendulum (27): K", rep["K"][0][0], 5e-3)
    add("pendulum (27): P", rep["P"][0][0], 0.05, ".2f")
    for (i, j) in ((0, 0), (0, 1), (1, 1)):
        add(f"pendulum (27): Psi_e[{i + 1},{j + 1}]", rep["Psi_e"][i][j], 0.02, ".2f")
    coop = load_system("coop-robots")
    cspec = numbers(coop.study.design, "coop-robots design")
    for w, tag in ((0.5, "halved Pm terms (run)"), (1.0, "as printed")):
        r = coop_motion_force(dict(cspec, pm_weight=w), {})["report"]
        if w == 0.5:
            add("coop (37): max ‖Le‖", r["max_norm_Le"], 0.05, ".2f")
            add("coop (37): max ‖Ls‖", r["max_norm_Ls"], 0.05, ".2f")
        add(f"coop (39), {tag}: kappa", r["kappa"], 1e-3)
        add(f"coop (39), {tag}: K (x I)", float(np.mean(np.diag(r["K"]))), 0.05, ".2f")
        add(f"coop (39), {tag}: Pm (x I)", float(np.mean(np.diag(r["Pm"]))), 0.2, ".1f")
    b = theorem3_wa_bound()
    for i in range(2):
        add(f"Theorem 3: sup abs wa_{i + 1} along qd (N m)", float(b["sup_wa"][i]), 0.02, ".2f")
        add(f"Theorem 3: sup abs W_uf,{i + 1} (N m)", float(b["sup_w_uf"][i]), 0.02, ".2f")
    thm3 = load_system("twolink-tsffa-thm3")
    add("Theorem 3: eta of twolink-tsffa-thm3 (N m)",
        evaluate_number(thm3.components["controller"].parameters["eta"], "eta"), 0.0, ".2f")
    return rows


def format_design_table(rows: list[dict[str, str]]) -> str:
    """Markdown table of :func:`design_rows`."""
    lines = ["<!-- written by python -m fuzzycosim.systems.studies (design_rows) -->",
             "| quantity | value | test tolerance |", "|---|---|---|"]
    lines += [f"| {r['quantity']} | {r['value']} | {r['tolerance']} |" for r in rows]
    return "\n".join(lines) + "\n"


def parse_design_table(text: str) -> dict[str, tuple[float, float]]:
    """``{quantity: (value, tolerance)}`` of a committed design table."""
    out = {}
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 3 and cells[0] not in ("quantity", "---") and not cells[0].startswith("-"):
            try:
                out[cells[0]] = (float(cells[1]), float(cells[2]))
            except ValueError:
                continue
    return out


def quote_in_readme(readme: Path, table: Path) -> bool:
    """Replace the README's block between ``<!-- begin docs/studies/NAME.md -->`` and
    ``<!-- end docs/studies/NAME.md -->`` with the table's text; False if there is none."""
    rel = table.relative_to(ROOT).as_posix()
    begin, end = f"<!-- begin {rel} -->", f"<!-- end {rel} -->"
    text = readme.read_text()
    i, j = text.find(begin), text.find(end)
    if i < 0 or j < i:
        return False
    readme.write_text(text[:i + len(begin)] + "\n" + table.read_text() + text[j:])
    return True


def write_all(designs: bool = True) -> list[Path]:
    """Write every study table and figure whose rows are committed, and the design table;
    quote each table in the README where it marks its place."""
    written = []
    for study in STUDIES.values():
        src = DOCS / f"{study.name}.csv"
        if not src.exists():
            logger.warning("%s: no committed rows (%s); skipped", study.name, src)
            continue
        rows = read_rows(src)
        md = DOCS / f"{study.name}.md"
        md.write_text(format_ratio_table(study, ratio_rows(study, rows)))
        written += [md, plot_ratios(study, rows, IMG / f"{study.name}-ratio.png")]
    for table in RUN_TABLES.values():
        if all((DOCS / "runs" / f"{sysname}.json").exists() for sysname, _ in table.systems):
            md = DOCS / f"{table.name}.md"
            md.write_text(format_run_table(table, run_table_rows(table)))
            written.append(md)
    if designs:
        path = DOCS / "designs.md"
        path.write_text(format_design_table(design_rows()))
        written.append(path)
    readme = ROOT / "README.md"
    for path in [w for w in written if w.suffix == ".md"]:
        if quote_in_readme(readme, path):
            written.append(readme)
    return written


def main(argv: list[str] | None = None) -> int:
    """Command line: write the tables; ``--import-sweep STUDY DIR`` first copies a sweep's rows."""
    ap = argparse.ArgumentParser(prog="python -m fuzzycosim.systems.studies", description=__doc__.splitlines()[0])
    ap.add_argument("--import-sweep", nargs=2, metavar=("STUDY", "RUN_DIR"),
                    help="copy RUN_DIR/results.csv to docs/studies/STUDY.csv first")
    ap.add_argument("--import-run", nargs=2, action="append", default=[], metavar=("SYSTEM", "RUN_DIR"),
                    help="keep RUN_DIR/run.json's metrics as docs/studies/runs/SYSTEM.json first (repeatable)")
    ap.add_argument("--no-designs", action="store_true", help="skip the design table (it solves the LMIs)")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    if args.import_sweep:
        name, run_dir = args.import_sweep
        if name not in STUDIES:
            ap.error(f"unknown study {name!r}; known: {', '.join(STUDIES)}")
        src = Path(run_dir) / "results.csv"
        if not src.exists():
            ap.error(f"{src} does not exist")
        DOCS.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(src, DOCS / f"{name}.csv")
    for system, run_dir in args.import_run:
        try:
            import_run(system, Path(run_dir))
        except (OSError, ValueError) as exc:
            ap.error(str(exc))
    for p in write_all(designs=not args.no_designs):
        logger.info("wrote %s", p.relative_to(ROOT))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
