"""Every FMU driven by a small C program through the FMI 2.0 C API, with an empty environment.

The program (``fmi_host.c``) dlopens the FMU's binary like Dymola, OMSimulator, fmusim or
a C++ master, instantiates it, runs setup and initialization, steps, terminates, frees,
dlcloses and returns from ``main`` (exit handlers run). It is started with ``env={}``
(as ``env -i``): the FMU's runtime loads libpython and finds numpy from the metadata
the build wrote into ``resources/runtime.cfg``; nothing is preloaded.
"""

from __future__ import annotations

import math
import shutil
import subprocess
from pathlib import Path

import fmpy
import pytest

from fuzzycosim.orchestrator.fmu import FmuInstance, load_image
from fuzzycosim.orchestrator.ssp import safe_extract

HERE = Path(__file__).resolve().parent
N_STEPS, H = 1000, 1e-3
# constant parts of the inputs: the cooperative robots need their static holding torques
OFFSETS = {"CooperativeRobots": [5.198979703, 13.432493359, -16.850184894, 9.375262412, -22.653272674,
                                 15.059298429] + [0.0] * 9}
FMU_NAMES = ["InvertedPendulum", "ReferenceGenerator", "FFBController", "FBController", "TwoLinkArm",
             "ArmFFBController", "ArmFBController", "TSFFAController", "CooperativeRobots", "ObjectReference",
             "MotionForceController", "DiffDriveCar", "CarSensors", "CarEKF", "CarKinematicController",
             "CarTorqueController", "UnicycleReference"]
#: FMUs that run without inputs (or with zero inputs) for the lifecycle tests
QUIET = ["InvertedPendulum", "ReferenceGenerator", "FFBController", "TwoLinkArm", "ArmFBController",
         "TSFFAController", "ObjectReference", "CarSensors", "CarEKF", "CarKinematicController",
         "UnicycleReference"]


@pytest.fixture(scope="module")
def host(tmp_path_factory: pytest.TempPathFactory) -> Path:
    if shutil.which("gcc") is None:
        pytest.skip("gcc is not installed")
    exe = tmp_path_factory.mktemp("host") / "fmi_host"
    include = Path(fmpy.__file__).parent / "c-code"
    subprocess.run(["gcc", "-O1", "-Wall", "-Werror", f"-I{include}", "-o", str(exe),
                    str(HERE / "fmi_host.c"), "-ldl", "-lm", "-lpthread"], check=True, capture_output=True)
    return exe


@pytest.fixture(scope="module")
def unzipped(fmu_paths: dict[str, Path], tmp_path_factory: pytest.TempPathFactory) -> dict[str, list[str]]:
    """``{name: [UNZIPDIR, MODEL_ID, GUID]}``: the host's three arguments per FMU."""
    root = tmp_path_factory.mktemp("unzipped")
    out = {}
    for name, path in fmu_paths.items():
        unzip = safe_extract(path, root / name)
        md = fmpy.read_model_description(str(path))
        out[name] = [str(unzip), md.coSimulation.modelIdentifier, md.guid]
    return out


def run_host(host: Path, *args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    """The C host with an empty environment."""
    return subprocess.run([str(host), *args], capture_output=True, text=True, timeout=timeout, env={},
                          check=False)


@pytest.mark.parametrize("name", FMU_NAMES)
def test_c_host_runs_fmu(host: Path, fmu_paths: dict[str, Path], unzipped: dict[str, list[str]],
                         name: str) -> None:
    """1000 steps with inputs set; outputs equal our Python host's to 1e-12; exit status 0."""
    md = fmpy.read_model_description(str(fmu_paths[name]))
    ins = [v for v in md.modelVariables if v.causality == "input" and v.type == "Real"]
    outs = [v for v in md.modelVariables if v.causality == "output" and v.type == "Real"][:8]
    proc = run_host(host, "run", *unzipped[name], str(N_STEPS), repr(H),
                    ",".join(str(v.valueReference) for v in ins), ",".join(str(v.valueReference) for v in outs),
                    ",".join(repr(x) for x in OFFSETS.get(name, [0.0] * len(ins))))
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


def test_reload_ten_times(host: Path, unzipped: dict[str, list[str]]) -> None:
    """dlopen, instantiate, step, free, dlclose, ten times in one process."""
    proc = run_host(host, "reload", *unzipped["InvertedPendulum"], "10")
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.split() == ["reloaded", "10"]


def test_invalid_parameter_is_error_then_new_instance_runs(host: Path, unzipped: dict[str, list[str]]) -> None:
    """A negative mass: fmi2Error at fmi2ExitInitializationMode with the exception in the log;
    the instance is freed and a new one runs."""
    proc = run_host(host, "error", *unzipped["InvertedPendulum"], "1", "-1")  # vr 1 = m
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.strip() == "error then ok"
    assert "parameter m = -1 must be > 0" in proc.stderr
    assert "FmuParameterError: parameter m = -1 must be > 0 (at slave.py:" in proc.stderr


def test_every_fmu_twice_in_one_process(host: Path, unzipped: dict[str, list[str]]) -> None:
    """Two instances of each of 11 FMUs alive at once in one C process, stepped in turn."""
    args = [a for n in QUIET for a in unzipped[n]]
    proc = run_host(host, "multi", *args)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.strip() == f"multi {2 * len(QUIET)} instances of {len(QUIET)} FMUs"


def test_instances_on_host_threads(host: Path, unzipped: dict[str, list[str]]) -> None:
    """Different FMUs started and stepped from different host threads at the same time
    (the interpreter is started once, under a lock shared by every FMU library)."""
    names = ["InvertedPendulum", "ReferenceGenerator", "CarEKF", "TwoLinkArm"]
    for _ in range(5):
        proc = run_host(host, "threads", *[a for n in names for a in unzipped[n]])
        assert proc.returncode == 0, proc.stderr[-3000:]
        assert proc.stdout.strip() == f"threads {len(names)}"


@pytest.mark.slow
def test_exit_status_zero_in_100_runs(host: Path, unzipped: dict[str, list[str]]) -> None:
    """A C host that loaded an FMU exits with status 0, 100 runs out of 100."""
    statuses = [run_host(host, "run", *unzipped["ReferenceGenerator"], "200", "0.001", "", "").returncode
                for _ in range(100)]
    assert statuses.count(0) == 100, statuses


def test_another_python_through_the_environment_variable(host: Path, unzipped: dict[str, list[str]],
                                                         tmp_path: Path) -> None:
    """FUZZYCOSIM_PYTHON names the Python executable to use instead of the recorded one; a
    wrong one is a clear error from fmi2Instantiate."""
    import sys

    ok = subprocess.run([str(host), "run", *unzipped["InvertedPendulum"], "10", "0.001", "", ""],
                        capture_output=True, text=True, timeout=120, env={"FUZZYCOSIM_PYTHON": sys.executable},
                        check=False)
    assert ok.returncode == 0, ok.stderr[-2000:]
    bad = subprocess.run([str(host), "run", *unzipped["InvertedPendulum"], "10", "0.001", "", ""],
                         capture_output=True, text=True, timeout=120,
                         env={"FUZZYCOSIM_PYTHON": str(tmp_path / "no-python")}, check=False)
    assert bad.returncode != 0
    assert "FUZZYCOSIM_PYTHON=" in bad.stderr and "not a working Python executable" in bad.stderr
