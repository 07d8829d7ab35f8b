"""Compiled kernels are found in the per-user cache by every checkout of one source version.

Two checkouts (e.g. two fresh clones, each with its own virtual environment) build an FMU
whose build interpreter differs; each run extracts it to a new folder. The FMU's vendored
package, and so the modules of its kernels, must be named the same in both, so that what
one process compiled another loads: numba's cached code is bound to its module by name.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from fuzzycosim.controllers import jit
from fuzzycosim.fmus import builder

ROOT = Path(__file__).resolve().parents[2]

#: load an extracted FMU's entry module, call one plant kernel, report the cache counters
SCRIPT = r"""
import importlib, importlib.util, json, sys
from pathlib import Path
import numpy as np
res = Path(sys.argv[1])
entry = (res / "slavemodule.txt").read_text().strip()
spec = importlib.util.spec_from_file_location(entry, res / f"{entry}.py")
mod = importlib.util.module_from_spec(spec)
sys.modules[entry] = mod
spec.loader.exec_module(mod)
pkg = entry.removesuffix("_entry")
dyn = importlib.import_module(f"{pkg}.fmus.inverted_pendulum.dynamics")
jit = importlib.import_module(f"{pkg}.controllers.jit")
out = np.empty(2)
dyn.pendulum_integrate(np.array([0.1, -0.2]), 1.5, 0.0, 1e-3, 2, 1.0, 0.1, 0.5, 9.8, out)
stats = [k.stats for k in jit.kernels()]
print(json.dumps({"pkg": pkg, "cache": str(jit.CACHE_DIR), "out": out.tolist(),
                  "hits": sum(sum(s.cache_hits.values()) for s in stats),
                  "misses": sum(sum(s.cache_misses.values()) for s in stats)}))
"""


def _build(out: Path, python_path: str, monkeypatch: pytest.MonkeyPatch) -> Path:
    """InvertedPendulum.fmu built as by an interpreter whose module search path is ``python_path``."""
    real = builder._interpreter()
    monkeypatch.setattr(builder, "_interpreter", lambda: {**real, "python_path": python_path})
    src = next(s for s in builder.discover_sources() if s.name == "InvertedPendulum")
    return builder.build_fmu(src, out, force=True).path


def _extract(fmu: Path, where: Path, mtime: float) -> Path:
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(where)
    for f in where.rglob("*"):
        os.utime(f, (mtime, mtime))
    return where / "resources"


def _run(resources: Path, cache: Path) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("FUZZYCOSIM_NO_JIT", "NUMBA_CACHE_DIR")}
    env["FUZZYCOSIM_NUMBA_CACHE"] = str(cache)
    proc = subprocess.run([sys.executable, "-c", SCRIPT, str(resources)], env=env, cwd=resources,
                          capture_output=True, text=True, timeout=600, check=False)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_vendored_package_name_does_not_depend_on_the_interpreter(tmp_path: Path,
                                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    """The build hash (and GUID) follow the interpreter; the vendored package, its sources and
    so the kernels' modules and cache keys do not."""
    a = _build(tmp_path / "a", "/clone-a/.venv/lib/python3.11/site-packages", monkeypatch)
    b = _build(tmp_path / "b", "/clone-b/.venv/lib/python3.11/site-packages", monkeypatch)
    with zipfile.ZipFile(a) as za, zipfile.ZipFile(b) as zb:
        assert za.read("resources/build-hash.txt") != zb.read("resources/build-hash.txt")
        entry = za.read("resources/slavemodule.txt")
        assert zb.read("resources/slavemodule.txt") == entry
        pkg = entry.decode().strip().removesuffix("_entry")
        code = sorted(n for n in za.namelist() if n.startswith(f"resources/{pkg}/"))
        assert code == sorted(n for n in zb.namelist() if n.startswith(f"resources/{pkg}/"))
        assert all(za.read(n) == zb.read(n) for n in code)


@pytest.mark.skipif(not jit.ENABLED, reason=f"kernels not compiled: {jit.REASON}")
def test_second_checkout_loads_the_kernels_the_first_compiled(tmp_path: Path,
                                                              monkeypatch: pytest.MonkeyPatch) -> None:
    """Built in two checkouts, extracted to two folders with other mtimes: the first process
    compiles (cache misses), the second loads every kernel it calls from the cache."""
    a = _build(tmp_path / "a", "/clone-a/.venv/lib/python3.11/site-packages", monkeypatch)
    b = _build(tmp_path / "b", "/clone-b/.venv/lib/python3.11/site-packages", monkeypatch)
    cache = tmp_path / "cache"
    first = _run(_extract(a, tmp_path / "xa", 1.7e9), cache)
    second = _run(_extract(b, tmp_path / "xb", 1.7e9 + 86400.0), cache)
    assert first["cache"] == second["cache"] == str(cache)
    assert first["misses"] > 0 and first["hits"] == 0, first
    assert second["misses"] == 0 and second["hits"] > 0, second
    assert second["out"] == first["out"]


WARM = r"""
import json, sys, time
from pathlib import Path
from fuzzycosim.app import warm_kernels
t0 = time.perf_counter()
times = warm_kernels(Path(sys.argv[1]), [sys.argv[2]])
print(json.dumps({"times": times, "wall": time.perf_counter() - t0}))
"""


@pytest.mark.slow
@pytest.mark.skipif(not jit.ENABLED, reason="numba is not importable")
def test_build_warm_fills_the_cache_for_the_next_process(fmu_dir: Path, tmp_path: Path) -> None:
    """``warm_kernels`` (``fuzzycosim build --warm``) compiles a system's kernels into an
    empty cache folder; a second process warming the same system writes nothing new (it
    loads every kernel) and takes less time."""
    env = {**os.environ, "FUZZYCOSIM_NUMBA_CACHE": str(tmp_path / "cache")}
    env.pop("FUZZYCOSIM_NO_JIT", None)
    runs = []
    for _ in range(2):
        out = subprocess.run([sys.executable, "-c", WARM, str(fmu_dir), "pendulum-fb"], env=env,
                             capture_output=True, text=True, check=True)
        runs.append((json.loads(out.stdout.strip().splitlines()[-1]),
                     sorted(p.name for p in (tmp_path / "cache").rglob("*") if p.is_file())))
    (first, files1), (second, files2) = runs
    assert first["times"]["pendulum-fb"] == first["times"]["pendulum-fb"]  # not NaN: the system started
    assert any(f.endswith(".nbi") for f in files1) and any(f.endswith(".nbc") for f in files1)
    assert files2 == files1  # nothing compiled again
    assert second["times"]["pendulum-fb"] < first["times"]["pendulum-fb"]
