"""The FMUs without numba: the pure-Python kernels give the compiled trajectories to 1e-12,
and each instance says once in its log that it runs them.

The same co-simulation (the FMUs as built, the orchestrator) runs in two fresh processes,
one with ``FUZZYCOSIM_NO_JIT=1`` (every kernel interpreted, as in a host whose Python has no
numba) and one compiled.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fuzzycosim.controllers import jit

ROOT = Path(__file__).resolve().parents[2]

SCRIPT = r"""
import json, sys
from pathlib import Path
from fuzzycosim.orchestrator.execution import Execution
from fuzzycosim.orchestrator.loader import load_system
from fuzzycosim.orchestrator.observer import Recorder
system = load_system(sys.argv[2])
stop = float(sys.argv[3])
ex = Execution(system, Path(sys.argv[1]), stop_time=stop)
rec = Recorder(sys.argv[4].split(","))
ex.add_observer(rec)
ex.run()
logs = {name: list(c.inst.log) for name, c in ex._comps.items()}
print(json.dumps({"names": rec.names, "data": rec.data.tolist(), "logs": logs}))
"""


def _run(fmu_dir: Path, name: str, stop: float, no_jit: bool, record: str) -> dict:
    env = dict(os.environ)
    env.pop("FUZZYCOSIM_NO_JIT", None)
    if no_jit:
        env["FUZZYCOSIM_NO_JIT"] = "1"
    proc = subprocess.run([sys.executable, "-c", SCRIPT, str(fmu_dir), name, str(stop), record], env=env, cwd=ROOT,
                          capture_output=True, text=True, timeout=600, check=False)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.mark.skipif(not jit.ENABLED, reason=f"kernels not compiled: {jit.REASON}")
@pytest.mark.parametrize("name,stop,step,kernels", [
    ("pendulum-ffb", 0.1, 1e-3, "plant,controller,reference"),
    ("twolink-ffb", 0.05, 1e-3, "plant,controller,reference"),
    ("car-fuzzy-ekf", 0.02, 1e-4, "plant,reference,sensors,ekf,kinematic,torque"),
    ("coop-robots", 0.02, 1e-3, "plant,controller,reference"),
])
def test_pure_python_fmus_equal_compiled_ones(fmu_dir: Path, name: str, stop: float, step: float,
                                              kernels: str) -> None:
    record = ",".join(f"{inst}.*" for inst in kernels.split(","))
    compiled = _run(fmu_dir, name, stop, no_jit=False, record=record)
    python = _run(fmu_dir, name, stop, no_jit=True, record=record)
    assert compiled["names"] == python["names"]
    a, b = np.array(compiled["data"]), np.array(python["data"])
    assert a.shape == b.shape and a.shape[0] == round(stop / step) + 1
    np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-12)
    for inst, lines in python["logs"].items():
        said = [line for line in lines if "pure Python" in line]
        if inst in kernels.split(","):
            assert len(said) == 1 and "FUZZYCOSIM_NO_JIT" in said[0], (inst, lines)
    for lines in compiled["logs"].values():
        assert not any("pure Python" in line for line in lines)


def test_no_writable_cache_folder_compiles_in_memory(tmp_path: Path) -> None:
    """With no writable cache candidate the kernels still compile, in memory only."""
    code = ("import numpy as np\n"
            "from fuzzycosim.controllers import jit\n"
            "from fuzzycosim.controllers.linalg import pairwise_sum\n"
            "assert jit.CACHE_DIR is None, jit.CACHE_DIR\n"
            "assert pairwise_sum(np.arange(20.0)) == 190.0\n"
            "print(jit.status())\n")
    blocked = tmp_path / "file"
    blocked.write_text("")  # a file, so no folder can be made below it
    env = {k: v for k, v in os.environ.items() if k != "FUZZYCOSIM_NO_JIT"}
    env.update(FUZZYCOSIM_NUMBA_CACHE=str(blocked / "a"), XDG_CACHE_HOME=str(blocked / "b"), HOME=str(blocked / "c"))
    proc = subprocess.run([sys.executable, "-c", code], env=env, cwd=ROOT, capture_output=True, text=True,
                          timeout=300, check=False)
    assert proc.returncode == 0, proc.stderr[-3000:]
    expected = "in memory only" if jit.ENABLED else "pure Python"
    assert expected in proc.stdout, proc.stdout
