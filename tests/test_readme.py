"""The README's examples run as written."""

from __future__ import annotations

import os
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _block_after(marker: str) -> str:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    start = text.index(marker) + len(marker)
    lines = []
    for line in text[start:].splitlines()[1:]:
        if line.strip() and not line.startswith("    "):
            break
        lines.append(line)
    return textwrap.dedent("\n".join(lines))


def test_step_api_example(fmu_dir: Path) -> None:
    """The Step API example (save, step, restore, step: bit-identical) runs as printed."""
    code = _block_after("**Step API.**")
    assert "restore_state" in code
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        exec(compile(code, "README.md", "exec"), {})  # noqa: S102 - the project's own README
    finally:
        os.chdir(cwd)


def test_quick_start_commands_are_the_tested_ones() -> None:
    """The quick start names the scenario and the CI entry point that exist."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert "fuzzycosim run pendulum-ffb --plot" in text
    assert "bash .ci/run" in text
    assert (ROOT / "systems" / "pendulum-ffb.yaml").exists()
    assert "pytest" in (ROOT / ".ci" / "run").read_text()
