"""Seed 001 Table I computed from the implemented rule bases."""

from __future__ import annotations

import pytest

from fuzzycosim.cli import main
from fuzzycosim.systems.tables import seed001_rows


def test_seed001_rule_counts() -> None:
    rows = {r["controller"]: r for r in seed001_rows()}
    assert rows["Example 1 (pendulum), FFB"]["rules"] == 15
    assert rows["Example 2 (two-link arm), FFB"]["rules"] == 3
    assert rows["Example 2 (two-link arm), FB"]["rules"] == 81
    assert rows["Example 2 (two-link arm), FFB"]["tuning parameters"] == 2 * 3 + 3 * 4
    assert rows["Example 2 (two-link arm), FB"]["tuning parameters"] == 2 * 81 + 81 * 4
    assert rows["Example 2 (two-link arm), FB"]["premise variables"].endswith("(4)")


def test_table_command(capsys: pytest.CaptureFixture) -> None:
    assert main(["table", "seed001"]) == 0
    out = capsys.readouterr().out
    assert "Table I" in out and "| 81 " in out and "| 3 " in out
    assert main(["table", "nope"]) == 2
