"""`fuzzycosim export FILE`: the loop FMU carries the system the file describes (YAML or
``.ssp``), not a bundled system of the same name; its instances leave no temporary folder."""

from __future__ import annotations

import io
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from lxml import etree

from fuzzycosim.app import export_loop

pytestmark = pytest.mark.slow
ROOT = Path(__file__).resolve().parents[2]

#: a small system of bundled FMUs: a pendulum pushed by a generator (no design)
SMALL = """name: {name}
stop_time: 1.0
step_size: 0.001
components:
  {plant}:
    fmu: InvertedPendulum
    parameters: {{m: 0.3, angle0: 0.02}}
  gen:
    fmu: ReferenceGenerator
    parameters: {{"amplitude[1]": 0.5}}
connections:
  - {{from: "gen.y[1]", to: {plant}.force, factor: 1.0}}
record: ["{plant}.angle"]
"""


def _write(tmp_path: Path, name: str, plant: str = "plant") -> Path:
    p = tmp_path / "system.yaml"
    p.write_text(SMALL.format(name=name, plant=plant))
    return p


def _starts(fmu: Path) -> dict[str, str]:
    """Start values of the loop FMU's parameters (its modelDescription.xml)."""
    with zipfile.ZipFile(fmu) as zf:
        root = etree.fromstring(zf.read("modelDescription.xml"))
    return {sv.get("name"): sv[0].get("start") for sv in root.iter("ScalarVariable")
            if sv.get("causality") == "parameter"}


def _packed_ssv(fmu: Path, component: str) -> dict[str, str]:
    """The parameter set of ``component`` in the system archive the loop FMU carries."""
    with zipfile.ZipFile(fmu) as zf, zipfile.ZipFile(io.BytesIO(zf.read("resources/system.ssp"))) as ssp:
        root = etree.fromstring(ssp.read(f"resources/{component}.ssv"))
    return {p.get("name"): p[0].get("value") for p in root.iter("{*}Parameter")}


def test_export_a_file_with_its_own_name(tmp_path: Path, fmu_dir: Path) -> None:
    """A name no bundled system has (was: unknown system 'my-pendulum')."""
    fmu = export_loop(_write(tmp_path, "my-pendulum"), fmu_dir.parent, tmp_path / "out")
    assert fmu.name == "MyPendulumLoop.fmu"
    starts = _starts(fmu)
    assert float(starts["plant.m"]) == 0.3 and float(starts["gen.amplitude[1]"]) == 0.5
    assert float(_packed_ssv(fmu, "plant")["m"]) == 0.3


def test_export_a_file_keeping_a_bundled_name(tmp_path: Path, fmu_dir: Path) -> None:
    """The file's parameters, not the bundled pendulum-ffb's (plant.m 0.1 there, 0.3 here),
    and the bundled system's packed archive is left as it is."""
    bundled = fmu_dir.parent / "systems" / "pendulum-ffb.ssp"
    before = bundled.read_bytes() if bundled.exists() else None
    fmu = export_loop(_write(tmp_path, "pendulum-ffb"), fmu_dir.parent, tmp_path / "out")
    starts = _starts(fmu)
    assert float(starts["plant.m"]) == 0.3
    assert "controller.K[1,1]" not in starts  # the file has no controller
    assert _packed_ssv(fmu, "plant")["m"] == "0.3"
    assert (bundled.read_bytes() if bundled.exists() else None) == before


def test_export_a_file_with_a_renamed_component(tmp_path: Path, fmu_dir: Path) -> None:
    """A bundled name with a component the bundled system does not have (was: internal
    error: KeyError)."""
    fmu = export_loop(_write(tmp_path, "pendulum-ffb", plant="cart"), fmu_dir.parent, tmp_path / "out")
    starts = _starts(fmu)
    assert float(starts["cart.m"]) == 0.3 and not any(n.startswith("plant.") for n in starts)
    assert float(_packed_ssv(fmu, "cart")["m"]) == 0.3


def test_export_an_ssp(tmp_path: Path, fmu_dir: Path) -> None:
    """An ``.ssp`` is exported as it is packed (its own parameter values)."""
    first = export_loop(_write(tmp_path, "my-pendulum"), fmu_dir.parent, tmp_path / "one")
    ssp = tmp_path / "mine.ssp"
    with zipfile.ZipFile(first) as zf:
        ssp.write_bytes(zf.read("resources/system.ssp"))
    fmu = export_loop(ssp, fmu_dir.parent, tmp_path / "two")
    assert _starts(fmu) == _starts(first)
    assert float(_packed_ssv(fmu, "plant")["m"]) == 0.3


HOST = """
import gc, os, sys
from pathlib import Path
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

fmu, unzip, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
tmp = Path(os.environ["TMPDIR"])
md = read_model_description(fmu)
extract(fmu, unzipdir=unzip)
vr = {v.name: v.valueReference for v in md.modelVariables}


def instance(i):
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName=f"loop{i}")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    s.doStep(0.0, 0.01)
    assert abs(s.getReal([vr["plant.angle"]])[0]) < 1
    return s


sizes = []
for i in range(n):  # terminated and freed
    s = instance(i)
    assert [p.name for p in tmp.glob("fcs_loop_*")], "no folder while the instance lives"
    s.terminate()
    s.freeInstance()
    print("after free", i, sorted(p.name.split("_")[1] for p in tmp.iterdir()), flush=True)
    assert not list(tmp.glob("fcs_loop_*")), list(tmp.iterdir())
    sizes.append(len(list(tmp.iterdir())))
assert len(set(sizes)) == 1, sizes  # nothing accumulates from one instance to the next
s = instance(n)  # freed without fmi2Terminate: released when the slave is collected
s.freeInstance()
gc.collect()
assert not list(tmp.glob("fcs_loop_*")), list(tmp.iterdir())
s = instance(n + 1)  # never freed: released at exit
print("live", len([p for p in tmp.glob("fcs_loop_*") if p.is_dir()]))
"""


def test_loop_instances_leave_no_temporary_folder(tmp_path: Path, fmu_dir: Path) -> None:
    """Instantiated, stepped, terminated and freed 5 times in one fmpy host: no ``fcs_loop_*``
    after each free (nor one freed without terminate), and nothing at all under the
    process's private TMPDIR after it exits (was: 656 KB per instance, never removed)."""
    fmu = export_loop(_write(tmp_path, "my-pendulum"), fmu_dir.parent, tmp_path / "out")
    private = tmp_path / "tmp"
    private.mkdir()
    env = {**os.environ, "TMPDIR": str(private)}
    proc = subprocess.run([sys.executable, "-c", HOST, str(fmu), str(tmp_path / "unzip"), "5"], env=env,
                          capture_output=True, text=True, timeout=300, cwd=str(ROOT), check=False)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert "live 1" in proc.stdout
    assert list(private.iterdir()) == []



def test_loop_freed_without_terminate_in_a_c_host_leaves_no_folder(tmp_path: Path, fmu_dir: Path) -> None:
    """A C host (empty environment, its own TMPDIR) runs the exported loop and frees it
    without fmi2Terminate: the runtime calls the slave's ``release`` at fmi2FreeInstance, so
    the temporary folder is gone although a C host never runs Python's exit handlers."""
    import shutil

    import fmpy

    from fuzzycosim.orchestrator.archive import safe_extract

    if shutil.which("gcc") is None:
        pytest.skip("gcc is not installed")
    exe = tmp_path / "fmi_host"
    subprocess.run(["gcc", "-O1", "-Wall", "-Werror", f"-I{Path(fmpy.__file__).parent / 'c-code'}", "-o", str(exe),
                    str(ROOT / "tests" / "host" / "fmi_host.c"), "-ldl", "-lm", "-lpthread"],
                   check=True, capture_output=True)
    fmu = export_loop(_write(tmp_path, "my-pendulum"), fmu_dir.parent, tmp_path / "out")
    md = fmpy.read_model_description(str(fmu))
    unzip = safe_extract(fmu, tmp_path / "unzip")
    private = tmp_path / "tmp"
    private.mkdir()
    proc = subprocess.run([str(exe), "free", str(unzip), md.coSimulation.modelIdentifier, md.guid, "20"],
                          env={"TMPDIR": str(private)}, capture_output=True, text=True, timeout=300, check=False)
    assert proc.returncode == 0 and "freed" in proc.stdout, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert list(private.iterdir()) == []
