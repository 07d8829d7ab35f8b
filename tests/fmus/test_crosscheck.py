"""FMI cross-check deliverables: fmpy's validators, and a re-simulation from _in.csv."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fmpy.cross_check import validate_result
from fmpy.cross_check.validate_vendor_repo import read_csv, validate_test_fmu

from fuzzycosim.orchestrator.crosscheck import STOP, simulate_in_child, write_crosscheck

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def deliverables(fmu_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> list[dict]:
    return write_crosscheck(fmu_dir, tmp_path_factory.mktemp("cross-check"))


def test_every_fmu_has_valid_deliverables(deliverables: list[dict], fmu_paths: dict[str, Path]) -> None:
    assert {r["fmu"] for r in deliverables} == set(fmu_paths)
    for r in deliverables:
        d = Path(r["dir"])
        name = r["fmu"]
        assert validate_test_fmu(str(d)) == [], name
        for f in (f"{name}.fmu", f"{name}_ref.csv", f"{name}_ref.opt", "ReadMe.txt"):
            assert (d / f).exists(), f
        assert (d / f"{name}_in.csv").exists() == (r["inputs"] > 0)


def test_resimulation_matches_reference(deliverables: list[dict], tmp_path: Path) -> None:
    """Plain fmpy.simulate_fmu from each _in.csv reproduces each _ref.csv."""
    for r in deliverables:
        d, name = Path(r["dir"]), r["fmu"]
        in_csv = d / f"{name}_in.csv"
        out = tmp_path / f"{name}.csv"
        simulate_in_child(d / f"{name}.fmu", in_csv if in_csv.exists() else None, out)
        ref = read_csv(d / f"{name}_ref.csv")
        res = read_csv(out)
        assert validate_result(res, ref, 0.0, STOP) is None, name
        for col in ref.dtype.names:
            np.testing.assert_allclose(res[col], ref[col], rtol=0, atol=1e-12, err_msg=f"{name}.{col}")
        assert len(ref) == round(STOP / 1e-3) + 1


@pytest.fixture(scope="module")
def deliverables3(fmu3_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> list[dict]:
    return write_crosscheck(fmu3_dir, tmp_path_factory.mktemp("cross-check3"), "3.0")


def test_fmi3_deliverables_validate_and_equal_the_fmi2_references(deliverables: list[dict],
                                                                  deliverables3: list[dict]) -> None:
    """``fmus/3.0/cs/x86_64-linux/...``: fmpy's validator finds no problem; each FMI 3.0
    reference (arrays in one cell) equals the FMI 2.0 one element by element to 1e-12 (the
    FMI 2.0 run takes its inputs through fmpy's interpolation, which rounds differently in
    the last bits: 2e-15 at most here)."""
    from fuzzycosim.orchestrator.crosscheck import read_csv3

    refs2 = {r["fmu"]: r for r in deliverables}
    assert set(refs2) == {r["fmu"] for r in deliverables3}
    for r in deliverables3:
        d, name = Path(r["dir"]), r["fmu"]
        assert "/fmus/3.0/cs/x86_64-linux/" in r["dir"]
        assert validate_test_fmu(str(d)) == [], name
        assert r["inputs"] == 0 or (d / f"{name}_in.csv").exists()
        cols, t, values = read_csv3(d / f"{name}_ref.csv")
        by = dict(zip(cols, values, strict=True))
        ref2 = read_csv(Path(refs2[name]["dir"]) / f"{name}_ref.csv")
        np.testing.assert_allclose(t, ref2["time"], rtol=0, atol=1e-12)
        for col in ref2.dtype.names[1:]:
            stem, _, idx = col.partition("[")
            v3 = by[stem][:, int(idx.rstrip("]")) - 1] if idx else by[col][:, 0]
            np.testing.assert_allclose(v3, ref2[col], rtol=0, atol=1e-12, err_msg=f"{name}.{col}")
