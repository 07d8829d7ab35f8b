"""Every FMU driven by a small C program through the FMI 2.0 C API (no Python host).

The program (``fmi_host.c``) dlopens the FMU's binary like Dymola, OMSimulator or a C++
master, instantiates it, runs setup and initialization, 1000 steps with inputs set,
terminate and free. pythonfmu's wrapper embeds CPython but does not link libpython:
the host preloads the shared libpython with RTLD_GLOBAL, and the embedded interpreter
finds numpy/scipy through PYTHONHOME and PYTHONPATH (the environment the README
documents for other tools).
"""

from __future__ import annotations

import math
import os
import shutil
import site
import subprocess
import sys
import sysconfig
from pathlib import Path

import fmpy
import pytest

from orchestrator.fmu import FmuInstance, load_image
from orchestrator.ssp import safe_extract

HERE = Path(__file__).resolve().parent
N_STEPS, H = 1000, 1e-3
# constant parts of the inputs: the cooperative robots need their static holding torques
OFFSETS = {"CooperativeRobots": [5.198979703, 13.432493359, -16.850184894, 9.375262412, -22.653272674,
                                 15.059298429] + [0.0] * 9}


def _libpython() -> Path | None:
    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        return None
    p = Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("LDLIBRARY")
    return p if p.exists() else None


@pytest.fixture(scope="module")
def host(tmp_path_factory: pytest.TempPathFactory) -> Path:
    if shutil.which("gcc") is None:
        pytest.skip("gcc is not installed")
    exe = tmp_path_factory.mktemp("host") / "fmi_host"
    include = Path(fmpy.__file__).parent / "c-code"
    subprocess.run(["gcc", "-O1", "-Wall", "-Werror", f"-I{include}", "-o", str(exe),
                    str(HERE / "fmi_host.c"), "-ldl", "-lm"], check=True, capture_output=True)
    return exe


def host_env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONHOME"] = sys.base_prefix
    env["PYTHONPATH"] = os.pathsep.join(site.getsitepackages())
    return env


@pytest.mark.parametrize("name", ["InvertedPendulum", "ReferenceGenerator", "FFBController",
                                  "FBController", "TwoLinkArm", "ArmFFBController",
                                  "ArmFBController", "TSFFAController", "CooperativeRobots",
                                  "ObjectReference", "MotionForceController", "DiffDriveCar",
                                  "CarSensors", "CarEKF", "CarKinematicController",
                                  "CarTorqueController", "UnicycleReference"])
def test_c_host_runs_fmu(host: Path, fmu_paths: dict[str, Path], tmp_path: Path, name: str) -> None:
    libpython = _libpython()
    if libpython is None:
        pytest.skip("this Python has no shared libpython to preload")
    unzip = safe_extract(fmu_paths[name], tmp_path / name)
    md = fmpy.read_model_description(str(fmu_paths[name]))
    ins = [v for v in md.modelVariables if v.causality == "input" and v.type == "Real"]
    outs = [v for v in md.modelVariables if v.causality == "output" and v.type == "Real"][:8]
    proc = subprocess.run(
        [str(host), str(libpython), str(unzip), md.coSimulation.modelIdentifier, md.guid,
         str(N_STEPS), repr(H), ",".join(str(v.valueReference) for v in ins),
         ",".join(str(v.valueReference) for v in outs),
         ",".join(repr(x) for x in OFFSETS.get(name, [0.0] * len(ins)))],
        capture_output=True, text=True, timeout=300, env=host_env(), check=False,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    fields = proc.stdout.split()
    assert fields[:2] == ["ok", str(N_STEPS)]
    c_values = [float(x) for x in fields[2:]]
    # the same inputs through our Python host give the same outputs
    inst = FmuInstance(f"pyhost_{name}", load_image(fmu_paths[name]))
    inst.instantiate()
    inst.setup_experiment(0.0, N_STEPS * H)
    inst.enter_initialization_mode()
    inst.exit_initialization_mode()
    inp = inst.make_real_port([v.name for v in ins], "test")
    out = inst.make_real_port([v.name for v in outs], "test")
    for k in range(N_STEPS):
        if ins:
            off = OFFSETS.get(name, [0.0] * len(ins))
            inp.write([off[i] + 0.01 * math.sin(0.001 * k + i) for i in range(len(ins))])
        inst.do_step(k * H, H)
    assert c_values == pytest.approx(list(out.read()), rel=0, abs=1e-12)
    inst.terminate()
    inst.free()
