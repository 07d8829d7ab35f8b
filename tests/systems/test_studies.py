"""The README's study and design tables are what the code writes (``fuzzycosim.systems.studies``).

A committed table that differs from the output of its writer, on the committed rows (the
studies) or recomputed (the designs, within the tolerance the table prints), fails here:
regenerate with ``python -m fuzzycosim.systems.studies``.
"""

from __future__ import annotations

import pytest

from fuzzycosim.systems import studies

README = studies.ROOT / "README.md"


@pytest.mark.parametrize("name", sorted(studies.STUDIES))
def test_committed_study_table_is_the_writers_output(name: str) -> None:
    """Seed 001 Fig. 4 (pendulum) and Fig. 9 (arm) as distributions over sampled points:
    the committed markdown equals the table computed from the committed rows."""
    study = studies.STUDIES[name]
    rows = studies.read_rows(studies.DOCS / f"{name}.csv")
    expected = studies.format_ratio_table(study, studies.ratio_rows(study, rows))
    assert (studies.DOCS / f"{name}.md").read_text() == expected
    assert (studies.IMG / f"{name}-ratio.png").stat().st_size > 5_000


@pytest.mark.parametrize("name", sorted(studies.STUDIES))
def test_readme_quotes_the_study_table(name: str) -> None:
    """The README carries the committed table verbatim (between its include markers)."""
    text = README.read_text()
    table = (studies.DOCS / f"{name}.md").read_text()
    assert table in text, f"README.md does not quote docs/studies/{name}.md"


def test_ratio_rows_count_wins_and_quantiles() -> None:
    """The summary itself on a hand-made table: ratios 0.5, 2, 1.5 (one point failed)."""
    study = studies.Study("x", "a", "b", (("m", "m"),), "t")
    rows = []
    for p, (ea, eb) in enumerate(((1.0, 2.0), (4.0, 2.0), (3.0, 2.0), (1.0, 1.0))):
        rows += [{"system": "a", "point": str(p), "status": "ok" if p < 3 else "failed", "m": str(ea)},
                 {"system": "b", "point": str(p), "status": "ok", "m": str(eb)}]
    (r,) = studies.ratio_rows(study, rows)
    assert r["pairs"] == "3 of 4"
    assert r["median FFB / FB"] == "1.500"
    assert r["min .. max"] == "0.500 .. 2.000"
    assert r["FFB smaller"] == "1 of 3 (33 %)"


@pytest.mark.slow
def test_committed_design_table_reproduces() -> None:
    """Pendulum LMI (27), cooperative robots (37)/(39) both readings, Theorem 3's bound:
    each committed value within its printed tolerance of the recomputed one, and the
    README quotes the committed table."""
    committed = studies.parse_design_table((studies.DOCS / "designs.md").read_text())
    fresh = {r["quantity"]: float(r["value"]) for r in studies.design_rows()}
    assert set(committed) == set(fresh)
    for q, (value, tol) in committed.items():
        assert abs(fresh[q] - value) <= tol + 1e-12, (q, fresh[q], value)
    assert (studies.DOCS / "designs.md").read_text() in README.read_text()


def test_design_table_parses() -> None:
    rows = studies.parse_design_table((studies.DOCS / "designs.md").read_text())
    assert rows and all(q.strip() for q in rows)


@pytest.mark.parametrize("name", sorted(studies.RUN_TABLES))
def test_committed_run_table_is_the_writers_output(name: str) -> None:
    """Seed 002 at C = 5 (Fig. 8 at the printed gain): the committed table equals the one
    written from the committed run metrics, and the README quotes it."""
    table = studies.RUN_TABLES[name]
    expected = studies.format_run_table(table, studies.run_table_rows(table))
    committed = (studies.DOCS / f"{name}.md").read_text()
    assert committed == expected
    assert committed in README.read_text()


@pytest.mark.slow
@pytest.mark.parametrize("system", [s for t in studies.RUN_TABLES.values() for s, _ in t.systems])
def test_committed_run_metrics_reproduce(system: str, tmp_path, fmu_dir) -> None:  # noqa: ANN001
    """Seed 002 at C = 5: the run behind the table, repeated (same seeds, deterministic),
    gives the committed metrics to 1e-6 relative (about 200 s per run on an idle core)."""
    import json

    from fuzzycosim.app import run_system

    info = run_system(system, out_dir=tmp_path / system, progress=False)
    committed = json.loads((studies.DOCS / "runs" / f"{system}.json").read_text())["metrics"]
    for key, m in committed.items():
        assert info["metrics"][key]["value"] == pytest.approx(m["value"], rel=1e-6), key
