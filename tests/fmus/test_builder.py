"""The FMU builder: incremental builds, deterministic archives, unit definitions."""

from __future__ import annotations

import zipfile
from pathlib import Path

import pytest

from fuzzycosim.fmus.builder import BuildError, _unit_exponents, build_all, discover_sources, source_digest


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
    from fuzzycosim.fmus.builder import build_fmu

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
            entry = zf.read("resources/slavemodule.txt").decode().strip()
            pkg = entry.removesuffix("_entry")
            assert pkg.startswith("fcs_") and f"resources/{pkg}/controllers/__init__.py" in zf.namelist()
            assert zf.read("resources/runtime.cfg").decode().count(f"entry={entry}\n") == 1
            names.add(pkg)
    assert len(names) == len(list(fmu_dir.glob("*.fmu")))


def test_vendored_imports_are_rewritten() -> None:
    """Absolute imports of the project's packages, also inside functions, go to the vendored
    package; line numbers stay; plain ``import <own package>`` is refused."""
    from fuzzycosim.fmus.builder import vendor_source

    text = ("from controllers.fuzzy import x\nimport numpy as np\n\n\ndef f():\n"
            "    from orchestrator.execution import Execution\n    from fmus import common\n")
    out = vendor_source(text, "fcs_p_1234", "m.py")
    assert out.splitlines()[0] == "from fcs_p_1234.controllers.fuzzy import x"
    assert "    from fcs_p_1234.orchestrator.execution import Execution" in out
    assert "    from fcs_p_1234.fmus import common" in out
    assert "import numpy as np" in out and out.count("\n") == text.count("\n")
    with pytest.raises(BuildError, match="m.py:2"):
        vendor_source("x = 1\nimport controllers.fuzzy\n", "fcs_p", "m.py")


def test_requirements_are_what_the_code_imports() -> None:
    """requirements.txt lists the third-party packages each FMU imports: numpy for every
    component, filterpy for the EKF (imported on demand, declared), never the design-only
    cvxpy/scipy of the controllers package."""
    from fuzzycosim.fmus.builder import requirements

    reqs = {s.name: requirements(s) for s in discover_sources()}
    assert reqs["InvertedPendulum"] == ["numpy"]
    assert reqs["CarEKF"] == ["filterpy", "numpy"]
    assert all("cvxpy" not in r and "scipy" not in r for r in reqs.values())
    assert all("numpy" in r for r in reqs.values())


def test_runtime_binary_has_no_python_dependency(fmu_dir: Path, tmp_path: Path) -> None:
    """The Linux binary links only libc (no libpython, no C++ runtime), resolves no Python
    symbol at load time, and has the FMU's own SONAME."""
    import shutil
    import subprocess

    if shutil.which("readelf") is None or shutil.which("nm") is None:
        pytest.skip("binutils not installed")
    for fmu in sorted(fmu_dir.glob("*.fmu")):
        with zipfile.ZipFile(fmu) as zf:
            lib = tmp_path / f"{fmu.stem}.so"
            lib.write_bytes(zf.read(f"binaries/linux64/{fmu.stem}.so"))
        dyn = subprocess.run(["readelf", "-d", str(lib)], capture_output=True, text=True, check=True).stdout
        assert f"Library soname: [{fmu.stem}.so]" in dyn
        needed = [ln.split("[")[1].rstrip("]") for ln in dyn.splitlines() if "(NEEDED)" in ln]
        assert needed == ["libc.so.6"], needed
        undef = subprocess.run(["nm", "-D", "--undefined-only", str(lib)], capture_output=True, text=True,
                               check=True).stdout
        assert "Py" not in undef and "_Z" not in undef


def test_no_c_compiler_is_one_clear_error(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """Without a C compiler the build fails with one line that says what to do."""
    from fuzzycosim.fmus import runtime
    from fuzzycosim.fmus.builder import build_fmu

    monkeypatch.setattr(runtime, "find_compiler", lambda platform: None)
    src = next(s for s in discover_sources() if s.name == "ReferenceGenerator")
    with pytest.raises(BuildError, match=r"no C compiler found .*apt-get install gcc.*--runtime pythonfmu") as info:
        build_fmu(src, tmp_path, force=True)
    assert "\n" not in str(info.value)


def test_win64_binary_is_the_runtime(fmu_dir: Path, tmp_path: Path) -> None:
    """With MinGW-w64 installed the win64 DLL is the project's runtime: a PE32+ DLL exporting
    the FMI 2.0 co-simulation API and importing only KERNEL32 and msvcrt (no Python)."""
    import shutil
    import subprocess

    from fuzzycosim.fmus.runtime import find_compiler

    objdump = shutil.which("x86_64-w64-mingw32-objdump")
    if find_compiler("win64") is None or objdump is None:
        pytest.skip("MinGW-w64 is not installed: the win64 binary is pythonfmu's wrapper")
    with zipfile.ZipFile(fmu_dir / "InvertedPendulum.fmu") as zf:
        dll = tmp_path / "InvertedPendulum.dll"
        dll.write_bytes(zf.read("binaries/win64/InvertedPendulum.dll"))
    info = subprocess.run([objdump, "-p", str(dll)], capture_output=True, text=True, check=True).stdout
    assert "pei-x86-64" in subprocess.run([objdump, "-f", str(dll)], capture_output=True, text=True,
                                          check=True).stdout
    imports = sorted({ln.split(":", 1)[1].strip() for ln in info.splitlines() if "DLL Name:" in ln})
    assert imports == ["KERNEL32.dll", "msvcrt.dll"], imports
    for fn in ("fmi2Instantiate", "fmi2DoStep", "fmi2GetReal", "fmi2SerializeFMUstate", "fmi2GetBooleanStatus"):
        assert fn in info


def test_without_mingw_no_win64_binary_and_one_warning(monkeypatch: pytest.MonkeyPatch, tmp_path: Path,
                                                       caplog: pytest.LogCaptureFixture) -> None:
    """Without MinGW-w64 on PATH (only the system C compiler left) an FMI 2.0 or 3.0 build
    ships no Windows binary, never pythonfmu's wrapper under the project runtime's
    generationTool, and says so in one warning per build, not one per FMU."""
    import logging
    import shutil

    from fuzzycosim.fmus.builder import build_all
    from fuzzycosim.fmus.runtime import find_compiler

    gcc = shutil.which("gcc") or shutil.which("cc")
    if gcc is None:
        pytest.skip("no C compiler")
    only_cc = tmp_path / "bin"
    only_cc.mkdir()
    (only_cc / "cc").symlink_to(gcc)
    for tool in ("as", "ld"):  # what the compiler driver runs
        if shutil.which(tool):
            (only_cc / tool).symlink_to(shutil.which(tool))
    monkeypatch.setenv("PATH", str(only_cc))
    monkeypatch.delenv("CC", raising=False)
    assert find_compiler("win64") is None and find_compiler("linux64") == str(only_cc / "cc")
    names = ["ReferenceGenerator", "ObjectReference"]
    for version, folder in (("2.0", "win64"), ("3.0", "x86_64-windows")):
        caplog.clear()
        with caplog.at_level(logging.WARNING, logger="fuzzycosim.fmus.builder"):
            results = build_all(tmp_path / version, force=True, only=names, fmi_version=version)
        warnings = [r.getMessage() for r in caplog.records if r.levelno >= logging.WARNING]
        assert len(warnings) == 1 and "no MinGW-w64 compiler" in warnings[0], warnings
        assert "without a Windows binary" in warnings[0]
        for r in results:
            with zipfile.ZipFile(r.path) as zf:
                listed = zf.namelist()
                md = zf.read("modelDescription.xml").decode()
                entry = next(n for n in listed if n.endswith("_entry.py"))
                assert "Py_IncRef" not in zf.read(entry).decode()  # no pythonfmu wrapper conventions
            assert not any(n.startswith(f"binaries/{folder}/") for n in listed), listed
            assert any(n.startswith("binaries/linux64/") or n.startswith("binaries/x86_64-linux/") for n in listed)
            assert "fuzzycosim FMI runtime" in md and "pythonfmu" not in md.split("generationTool=")[1][:80]
