"""Foreign-runtime workarounds (``orchestrator/quirks.py``), each with its reason shown.

FMUs built with ``--runtime pythonfmu`` (pythonfmu 0.7's wrapper) get every workaround;
the project's own runtime gets none. The pythonfmu cases run in child processes: a
process that loaded the wrapper cannot finalize normally (that is one of the quirks).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from fmpy import read_model_description

from fuzzycosim.fmus.builder import build_all
from fuzzycosim.orchestrator.fmu import FmuInstance, load_image
from fuzzycosim.orchestrator.quirks import OWN_RUNTIME, PYTHONFMU_WRAPPER, quirks_for

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def wrapper_fmu(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """InvertedPendulum built on pythonfmu's wrapper."""
    out = tmp_path_factory.mktemp("pythonfmu")
    (result,) = build_all(out, only=["InvertedPendulum"], runtime="pythonfmu")
    return result.path


def _child(code: str, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=120,
                          cwd=str(ROOT), check=False)


def _mapped(path_part: str) -> bool:
    return path_part in Path("/proc/self/maps").read_text()


def test_quirks_are_chosen_by_generation_tool(wrapper_fmu: Path, fmu_paths: dict[str, Path]) -> None:
    assert quirks_for(read_model_description(str(wrapper_fmu))) is PYTHONFMU_WRAPPER
    assert quirks_for(read_model_description(str(fmu_paths["InvertedPendulum"]))) is OWN_RUNTIME


def test_own_runtime_is_unloaded_with_its_last_instance(fmu_paths: dict[str, Path], tmp_path: Path) -> None:
    """No quirk: each instance has its own callbacks and the library goes with the instances
    (a private copy of the FMU, so that no other test's instance holds the library)."""
    import shutil

    copy = tmp_path / "ReferenceGenerator.fmu"
    shutil.copy(fmu_paths["ReferenceGenerator"], copy)
    img = load_image(copy)
    lib = str(img.unzip_dir / "binaries" / "linux64" / "ReferenceGenerator.so")
    insts = [FmuInstance(f"unload{i}", img) for i in range(2)]
    for inst in insts:
        inst.instantiate()
    assert _mapped(lib)
    assert insts[0]._callbacks is not insts[1]._callbacks
    for inst in insts:
        inst.free()
    assert not _mapped(lib)


KEEP_LOADED = """
import sys
from pathlib import Path
from fuzzycosim.orchestrator.fmu import FmuInstance, load_image
from fuzzycosim.orchestrator.quirks import exit_process
img = load_image(Path(sys.argv[1]))
lib = str(img.unzip_dir / "binaries" / "linux64" / "InvertedPendulum.so")
a, b = FmuInstance("a", img), FmuInstance("b", img)
for i in (a, b):
    i.instantiate()
shared = a._callbacks is b._callbacks
for i in (a, b):
    i.free()
still = lib in Path("/proc/self/maps").read_text()
print("shared" if shared else "own", "loaded" if still else "unloaded")
exit_process(0)
"""


def test_wrapper_shares_one_logger_and_stays_loaded(wrapper_fmu: Path) -> None:
    """shared_logger and keep_loaded: one immortal callback structure for all instances, and
    the library is not unloaded after its instances are freed."""
    proc = _child(KEEP_LOADED, str(wrapper_fmu))
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.split() == ["shared", "loaded"]


LEAK_AFTER_FATAL = """
import gc, sys
from pathlib import Path
from fuzzycosim.orchestrator.errors import FMUError
from fuzzycosim.orchestrator.fmu import FmuInstance, load_image
from fuzzycosim.orchestrator.quirks import exit_process
img = load_image(Path(sys.argv[1]))
statuses = []
for i in range(5):
    inst = FmuInstance(f"p{i}", img)
    inst.instantiate()
    inst.setup_experiment(0.0, None)
    inst.enter_initialization_mode()
    inst.set_start("m", -1.0, "test")
    try:
        inst.exit_initialization_mode()
    except FMUError as exc:
        statuses.append(exc.status)
    inst.free()
    gc.collect()
junk = [{"a": bytearray(100)} for _ in range(100000)]
gc.collect()
print(*statuses)
exit_process(0)
"""


def test_wrapper_instances_are_leaked_after_fatal(wrapper_fmu: Path) -> None:
    """leak_after_fatal: the wrapper reports an invalid parameter as fmi2Fatal; freeing such
    an instance would corrupt the heap, so it is not freed and the process goes on."""
    proc = _child(LEAK_AFTER_FATAL, str(wrapper_fmu))
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.split() == ["4"] * 5


EXIT = """
import sys
from pathlib import Path
from fuzzycosim.orchestrator.fmu import FmuInstance, load_image
from fuzzycosim.orchestrator.quirks import exit_process
inst = FmuInstance("x", load_image(Path(sys.argv[1])))
inst.instantiate()
inst.free()
exit_process(int(sys.argv[2]))
print("returned")
sys.exit(5)
"""


def test_exit_process_only_for_the_wrapper(wrapper_fmu: Path, fmu_paths: dict[str, Path]) -> None:
    """exit_without_finalization: a process that loaded the wrapper ends through os._exit with
    the given status; with the project's runtime exit_process returns and the process exits
    normally."""
    wrapper = _child(EXIT, str(wrapper_fmu), "3")
    assert wrapper.returncode == 3 and "returned" not in wrapper.stdout, wrapper.stderr[-2000:]
    own = _child(EXIT, str(fmu_paths["InvertedPendulum"]), "3")
    assert own.returncode == 5 and "returned" in own.stdout, own.stderr[-2000:]
