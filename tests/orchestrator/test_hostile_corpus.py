"""The hostile file and command-line corpus (benchmarks/hostile_files.py), case by case.

Each case runs the command line in a child process in an empty folder: the expected exit
status and one-line error, nothing written outside the workspace, no temporary folder
left, peak memory under the case's bound, and the case's own check of the files on disk.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from benchmarks.hostile_files import CASES, Case, Context, make_context, run_case


@pytest.fixture(scope="module")
def context(fmu_dir: Path) -> Context:
    return make_context(fmu_dir.parent)


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_hostile_case_holds(case: Case, context: Context, tmp_path: Path) -> None:
    outcome = run_case(case, context, tmp_path)
    if outcome.skipped:
        pytest.skip(outcome.skipped)
    assert outcome.held, f"{case.name}: {'; '.join(outcome.reasons)}\n{outcome.stderr[-800:]}"


def test_corpus_covers_every_class() -> None:
    kinds = {c.kind for c in CASES}
    assert kinds == {"confinement", "resources", "data", "one-line"}
    assert len(CASES) >= 40
    assert len({c.name for c in CASES}) == len(CASES)
