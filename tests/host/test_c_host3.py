"""Every FMI 3.0 FMU driven by a small C program through the FMI 3.0 C API, with an empty environment.

The program (``fmi3_host.c``) dlopens the FMU's ``binaries/x86_64-linux`` library, looks up
every function of ``fmi3Functions.h``, instantiates (co-simulation), initializes, steps with
array inputs set and outputs read, saves/serializes/restores the state, terminates, frees,
dlcloses and returns from ``main``. It is started with ``env={}`` (as ``env -i``).
"""

from __future__ import annotations

import math
import shutil
import subprocess
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.fmi3 import FMU3Slave

from fuzzycosim.fmus.builder import FMI3_SUBDIR, build_all
from fuzzycosim.orchestrator.ssp import safe_extract

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
N_STEPS, H = 1000, 1e-3
OFFSETS = {"CooperativeRobots": [5.198979703, 13.432493359, -16.850184894, 9.375262412, -22.653272674,
                                 15.059298429] + [0.0] * 9}
FMU_NAMES = ["InvertedPendulum", "ReferenceGenerator", "FFBController", "FBController", "TwoLinkArm",
             "ArmFFBController", "ArmFBController", "TSFFAController", "CooperativeRobots", "ObjectReference",
             "MotionForceController", "DiffDriveCar", "CarSensors", "CarEKF", "CarKinematicController",
             "CarTorqueController", "UnicycleReference"]


@pytest.fixture(scope="module")
def host3(tmp_path_factory: pytest.TempPathFactory) -> Path:
    if shutil.which("gcc") is None:
        pytest.skip("gcc is not installed")
    exe = tmp_path_factory.mktemp("host3") / "fmi3_host"
    include = Path(fmpy.__file__).parent / "c-code"
    subprocess.run(["gcc", "-O1", "-Wall", "-Werror", f"-I{include}", "-o", str(exe), str(HERE / "fmi3_host.c"),
                    "-ldl", "-lm"], check=True, capture_output=True)
    return exe


@pytest.fixture(scope="module")
def unzipped3(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[list[str], Path]]:
    """``{name: ([UNZIPDIR, MODEL_ID, TOKEN], fmu)}`` of every FMI 3.0 FMU."""
    results = build_all(ROOT / "build" / "fmus" / FMI3_SUBDIR, fmi_version="3.0")
    root = tmp_path_factory.mktemp("unzipped3")
    out = {}
    for r in results:
        unzip = safe_extract(r.path, root / r.name)
        md = fmpy.read_model_description(str(r.path))
        out[r.name] = ([str(unzip), md.coSimulation.modelIdentifier, md.instantiationToken], r.path)
    return out


def run_host(host: Path, *args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    """The C host with an empty environment."""
    return subprocess.run([str(host), *args], capture_output=True, text=True, timeout=timeout, env={}, check=False)


def _size(v: fmpy.model_description.ModelVariable) -> int:
    return int(np.prod(v.shape)) if v.shape else 1


def test_all_seventeen() -> None:
    assert len(FMU_NAMES) == 17


@pytest.mark.parametrize("name", FMU_NAMES)
def test_c_host_runs_fmi3_fmu(host3: Path, unzipped3: dict[str, tuple[list[str], Path]], name: str) -> None:
    """1000 steps with array inputs set, a state round trip halfway; the outputs equal fmpy's
    FMI 3.0 run of the same inputs bit for bit; exit status 0."""
    args, path = unzipped3[name]
    md = fmpy.read_model_description(str(path))
    ins = sorted((v for v in md.modelVariables if v.causality == "input"), key=lambda v: v.valueReference)
    outs = [v for v in md.modelVariables if v.causality == "output" and v.type == "Float64"]
    time_vr = next(v.valueReference for v in md.modelVariables if v.causality == "independent")
    n_in = sum(map(_size, ins))
    offsets = OFFSETS.get(name, [0.0] * n_in)
    proc = run_host(host3, "run", *args, str(N_STEPS), repr(H), str(time_vr),
                    ",".join(f"{v.valueReference}:{_size(v)}" for v in ins),
                    ",".join(f"{v.valueReference}:{_size(v)}" for v in outs), ",".join(repr(x) for x in offsets))
    assert proc.returncode == 0, proc.stderr[-3000:]
    fields = proc.stdout.split()
    assert fields[:2] == ["ok", str(N_STEPS)]
    c_values = [float(x) for x in fields[2:]]
    # the same inputs through fmpy's FMI 3.0 binding
    fmu = FMU3Slave(guid=md.instantiationToken, unzipDirectory=args[0], modelIdentifier=args[1],
                    instanceName=f"py_{name}")
    fmu.instantiate()
    fmu.enterInitializationMode(startTime=0.0, stopTime=N_STEPS * H)
    fmu.exitInitializationMode()
    in_vrs = [v.valueReference for v in ins]
    out_vrs = [v.valueReference for v in outs]
    n_out = sum(map(_size, outs))
    for k in range(N_STEPS):
        if in_vrs:
            fmu.setFloat64(in_vrs, [offsets[i] + 0.01 * math.sin(0.001 * k + i) for i in range(n_in)])
        fmu.doStep(k * H, H)
    py_values = fmu.getFloat64(out_vrs, nValues=n_out) if out_vrs else []
    fmu.terminate()
    fmu.freeInstance()
    assert len(c_values) == n_out
    assert c_values == py_values


def test_c_host_invalid_calls(host3: Path, unzipped3: dict[str, tuple[list[str], Path]]) -> None:
    """Unknown value reference, wrong nValues, wrong type, no event mode, no model exchange,
    wrong token: fmi3Error (or no instance) with the reason in the log, and the instance still steps;
    after fmi3Reset it initializes and steps again. Calls out of FMI 3.0's order (a step before
    initialization, exit before enter) are fmi3Error; after the first only fmi3Reset works."""
    args, path = unzipped3["TwoLinkArm"]
    md = fmpy.read_model_description(str(path))
    tau = next(v for v in md.modelVariables if v.name == "tau")
    proc = run_host(host3, "bad", *args, str(tau.valueReference), str(_size(tau)))
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.strip() == "bad ok"
    assert "value reference 99999 is not a variable of this FMU" in proc.stderr
    assert "is a Float64 variable, not Int32" in proc.stderr
    assert "instantiation token {not-the-token} does not match" in proc.stderr
    # the runtime enforces the FMI 3.0 calling sequence (its messages name the FMI 3.0 functions)
    seq = "(FMI 3.0 calling sequence)"
    assert f"fmi3DoStep: not allowed while the instance is instantiated (initialization has not begun) {seq}" \
        in proc.stderr
    assert "fmi3ExitInitializationMode: not allowed while the instance is in the error state" in proc.stderr
    assert "fmi3ExitInitializationMode: not allowed while the instance is instantiated" in proc.stderr
    assert "fmi2" not in proc.stderr
