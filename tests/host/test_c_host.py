"""Every FMU driven by a small C program through the FMI 2.0 C API, with an empty environment.

The program (``fmi_host.c``) dlopens the FMU's binary like Dymola, OMSimulator, fmusim or
a C++ master, instantiates it, runs setup and initialization, steps, terminates, frees,
dlcloses and returns from ``main`` (exit handlers run). It is started with ``env={}``
(as ``env -i``): the FMU's runtime loads libpython and finds numpy from the metadata
the build wrote into ``resources/runtime.cfg``; nothing is preloaded.
"""

from __future__ import annotations

import math
import os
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


def _other_python() -> tuple[Path | None, Path | None]:
    """A Python other than the build one that the FMUs accept (newest first), and one older
    than they accept, from pyenv's versions or PATH (None where there is none)."""
    import re
    import sys

    from fuzzycosim.fmus.runtime import python_requires

    need = tuple(int(x) for x in python_requires().split("."))
    found: dict[tuple[int, int], Path] = {}
    dirs = sorted(Path("/root/.pyenv/versions").glob("*/bin")) if Path("/root/.pyenv/versions").is_dir() else []
    for d in [*dirs, *map(Path, os.environ.get("PATH", "").split(os.pathsep))]:
        for exe in d.glob("python3.*"):
            m = re.fullmatch(r"python(\d+)\.(\d+)", exe.name)
            if m and os.access(exe, os.X_OK):
                found.setdefault((int(m.group(1)), int(m.group(2))), exe)
    build = sys.version_info[:2]
    newer = [found[v] for v in sorted(found, reverse=True) if v >= need and v != build]
    older = [found[v] for v in sorted(found, reverse=True) if v < need]
    return (newer[0] if newer else None), (older[0] if older else None)


@pytest.fixture(scope="module")
def other_venv(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A throwaway virtual environment of another Python with numpy (``bin/`` is returned)."""
    exe, _ = _other_python()
    if exe is None:
        pytest.skip("no Python other than the build interpreter that the FMUs accept is installed")
    venv = tmp_path_factory.mktemp("other_python") / "venv"
    made = subprocess.run([str(exe), "-m", "venv", str(venv)], capture_output=True, text=True, check=False)
    pip = subprocess.run([str(venv / "bin" / "python"), "-m", "pip", "install", "-q", "numpy"],
                         capture_output=True, text=True, timeout=600, check=False) if made.returncode == 0 else made
    if pip.returncode != 0:
        pytest.skip(f"cannot make a virtual environment of {exe} with numpy: {(pip.stderr or '').strip()[-300:]}")
    return venv / "bin"


def _hidden(paths: list[str], command: list[str], env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    """``command`` in a mount namespace where each of ``paths`` is an empty folder."""
    import shlex
    import tempfile

    empty = tempfile.mkdtemp(prefix="fcs_empty_")
    binds = " && ".join(f"mount --bind {shlex.quote(empty)} {shlex.quote(p)}" for p in paths)
    script = f"{binds} && exec env -i {' '.join(shlex.quote(f'{k}={v}') for k, v in env.items())} " + \
        " ".join(shlex.quote(c) for c in command)
    try:
        return subprocess.run(["unshare", "-m", "sh", "-c", script], capture_output=True, text=True, timeout=300,
                              check=False)
    finally:
        os.rmdir(empty)


def _can_hide() -> str | None:
    if shutil.which("unshare") is None:
        return "unshare is not installed"
    probe = subprocess.run(["unshare", "-m", "sh", "-c", "mount --bind / /mnt"], capture_output=True, text=True,
                           check=False)
    return None if probe.returncode == 0 else f"cannot make a mount namespace here: {probe.stderr.strip()}"


def test_another_machine_finds_a_python_on_path(host: Path, fmu_paths: dict[str, Path],
                                                unzipped: dict[str, list[str]], other_venv: Path,
                                                tmp_path: Path) -> None:
    """With the build interpreter and its virtual environment gone (empty folders bound over
    them), the runtime takes the first Python on PATH that is recent enough and imports the
    FMU's requirements: an older Python named python3 and one without numpy are passed over,
    the other Python's environment runs the FMU like the build interpreter (to 1e-12), and
    the log says which Python it took. With none usable, fmi2Instantiate names every one it
    tried and why."""
    import sys

    reason = _can_hide()
    if reason:
        pytest.skip(reason)
    hide = list(dict.fromkeys([sys.base_prefix, sys.prefix]))
    _, older = _other_python()
    first = tmp_path / "first"
    first.mkdir()
    if older is not None:
        (first / "python3").symlink_to(older)
    md = fmpy.read_model_description(str(fmu_paths["InvertedPendulum"]))
    ins = [str(v.valueReference) for v in md.modelVariables if v.causality == "input" and v.type == "Real"]
    outs = [str(v.valueReference) for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    args = ["run", *unzipped["InvertedPendulum"], "200", "0.001", ",".join(ins), ",".join(outs),
            ",".join("0.5" for _ in ins)]
    ref = run_host(host, *args)
    assert ref.returncode == 0, ref.stderr[-2000:]
    path = f"{first}:/usr/bin:/bin:{other_venv}"
    proc = _hidden(hide, [str(host), *args], {"PATH": path})
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert f"using {other_venv}/python3 (Python " in proc.stderr
    assert [float(x) for x in proc.stdout.split()[2:]] == pytest.approx(
        [float(x) for x in ref.stdout.split()[2:]], rel=0, abs=1e-12)
    bad = _hidden(hide, [str(host), *args], {"PATH": str(first)})
    assert bad.returncode != 0
    assert "no usable Python found (the build interpreter: " in bad.stderr and " is not there" in bad.stderr
    if older is not None:
        assert f"{first}/python3: Python {'.'.join(older.name[6:].split('.')[:2])}, older than the" in bad.stderr


def test_calls_out_of_order_are_refused(host: Path, fmu_paths: dict[str, Path],
                                        unzipped: dict[str, list[str]]) -> None:
    """FMI 2.0's calling sequence is enforced by the runtime: a Real read before
    initialization, fmi2SetupExperiment in or after initialization, a second fmi2Terminate,
    fmi2SetReal after it, and a NULL instance name, GUID or callback struct are refused with
    the reason in the log; after a refusal only fmi2Reset (or freeing) works, and after it
    the instance initializes and steps again."""
    md = fmpy.read_model_description(str(fmu_paths["InvertedPendulum"]))
    vr = next(v.valueReference for v in md.modelVariables if v.causality == "output")
    proc = run_host(host, "order", *unzipped["InvertedPendulum"], str(vr))
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.strip() == "order ok"
    err = proc.stderr
    seq = "(FMI 2.0 calling sequence)"
    assert f"fmi2GetReal: not allowed while the instance is instantiated (initialization has not begun) {seq}" in err
    assert "fmi2SetupExperiment: not allowed while the instance is in the error state, where only freeing, " \
           "resetting and restoring an FMU state are allowed" in err
    assert f"fmi2SetupExperiment: not allowed while the instance is in initialization mode {seq}" in err
    assert f"fmi2SetupExperiment: not allowed while the instance is stepping (initialization has ended) {seq}" in err
    assert f"fmi2SetReal: not allowed while the instance is terminated {seq}" in err
    assert f"fmi2Terminate: not allowed while the instance is terminated {seq}" in err
    assert "no instance name given" in err and "no GUID given" in err
    assert "no callback functions or no logger given; refused" in err


def test_start_up_lock_leaves_nothing_behind(host: Path, unzipped: dict[str, list[str]]) -> None:
    """Four FMU libraries starting the interpreter from four host threads at once, twice:
    no semaphore or lock file is left (the lock is an abstract socket address that the
    kernel releases with the process)."""
    shm = Path("/dev/shm")
    before = {p.name for p in shm.glob("*fuzzycosim*")} if shm.is_dir() else set()
    names = ["InvertedPendulum", "ReferenceGenerator", "CarEKF", "TwoLinkArm"]
    for _ in range(2):
        proc = run_host(host, "threads", *[a for n in names for a in unzipped[n]])
        assert proc.returncode == 0, proc.stderr[-3000:]
    after = {p.name for p in shm.glob("*fuzzycosim*")} if shm.is_dir() else set()
    assert after <= before, sorted(after - before)
