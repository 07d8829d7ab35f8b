"""The FMU builder: incremental builds, deterministic archives, unit definitions."""

from __future__ import annotations

import zipfile
from pathlib import Path

import pytest

from fmus.builder import BuildError, _unit_exponents, build_all, discover_sources, source_digest


def test_incremental_build_skips_unchanged(fmu_dir: Path) -> None:
    """A second build of unchanged sources rebuilds nothing; the stored hash is the digest."""
    again = build_all(fmu_dir)
    assert again and not any(r.rebuilt for r in again)
    for src in discover_sources():
        with zipfile.ZipFile(fmu_dir / f"{src.name}.fmu") as zf:
            assert zf.read("resources/build-hash.txt").decode() == source_digest(src)


def test_forced_build_is_byte_identical(fmu_dir: Path, tmp_path: Path) -> None:
    """Builds are deterministic: forcing a rebuild into another folder gives the same bytes."""
    src = next(s for s in discover_sources() if s.name == "InvertedPendulum")
    from fmus.builder import build_fmu

    r = build_fmu(src, tmp_path, force=True)
    assert r.rebuilt
    assert (tmp_path / "InvertedPendulum.fmu").read_bytes() == (fmu_dir / "InvertedPendulum.fmu").read_bytes()


def test_unit_parser() -> None:
    assert _unit_exponents("N.m") == {"kg": 1, "m": 2, "s": -2}
    assert _unit_exponents("N.s/rad") == {"kg": 1, "m": 1, "s": -1, "rad": -1}
    assert _unit_exponents("m/s2") == {"m": 1, "s": -2}
    assert _unit_exponents("1") == {}
    with pytest.raises(BuildError, match="unknown symbol"):
        _unit_exponents("furlong")


def test_vendored_code_uses_private_package_names(fmu_dir: Path) -> None:
    """Each FMU carries the project's code under its own package name (no collisions)."""
    names = set()
    for fmu in fmu_dir.glob("*.fmu"):
        with zipfile.ZipFile(fmu) as zf:
            pkg = zf.read("resources/slavemodule.txt").decode().strip()
            assert pkg.startswith("fcs_") and f"resources/{pkg}/controllers/__init__.py" in zf.namelist()
            names.add(pkg)
    assert len(names) == len(list(fmu_dir.glob("*.fmu")))
