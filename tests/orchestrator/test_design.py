"""The gain design step: stored parameters, reuse, and a clear error when infeasible."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fuzzycosim.cli import main
from fuzzycosim.controllers import lmi_matrix

SYSTEMS = Path(__file__).resolve().parents[2] / "systems"


def _variant(tmp_path: Path, extra: str) -> Path:
    text = (SYSTEMS / "pendulum-ffb.yaml").read_text()
    text = text.replace("name: pendulum-ffb", "name: pendulum-ffb-variant")
    text = text.replace("  Q: 0.1\n", f"  Q: 0.1\n{extra}")
    path = tmp_path / "pendulum-ffb-variant.yaml"
    path.write_text(text)
    return path


def test_design_writes_gains_that_satisfy_the_lmi(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """`fuzzycosim design` stores K and the report; the stored K, P satisfy N + Q < 0."""
    rc = main(["design", "pendulum-ffb", "--build-dir", str(tmp_path), "--force"])
    assert rc == 0
    import json

    rec = json.loads((tmp_path / "design" / "pendulum-ffb.json").read_text())
    rep = rec["report"]
    K, P = np.array(rep["K"]), np.array(rep["P"])
    N = lmi_matrix(K, P, np.array([[2.0]]), rep["rho1"], np.array(rep["Q"]), np.array(rep["Psi_e"]))
    assert np.max(np.linalg.eigvalsh(N)) < 0
    assert rec["parameters"]["K[1,1]"] == pytest.approx(K[0, 0])
    assert K[0, 0] > 0 and P[0, 0] > 0
    out = capsys.readouterr().out
    assert "K[1,1]" in out


def test_infeasible_design_is_one_line_error(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """An actuator bound below the needed gain makes the LMI infeasible: one line, exit 2."""
    path = _variant(tmp_path, "  k_max: 1.0\n")
    rc = main(["design", str(path), "--build-dir", str(tmp_path)])
    err = capsys.readouterr().err
    assert rc == 2
    # the progress announcement of the design ("<system>: designing the gains ..."), then
    # the error as one line
    lines = err.splitlines()
    errors = [line for line in lines if line.startswith("fuzzycosim: error:")]
    assert len(errors) == 1 and lines[-1] == errors[0] and "infeasible" in errors[0]
    assert all(line.startswith("pendulum-ffb-variant: designing") for line in lines[:-1]), lines
    assert "Traceback" not in err
