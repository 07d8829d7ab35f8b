"""FMI cross-check deliverables for every built FMU (``fuzzycosim crosscheck``).

For each FMU the command writes, in the layout of the FMI cross-check repository
(``<out>/fmus/2.0/cs/linux64/fuzzycosim/<version>/<Name>/``, and for FMI 3.0 builds
``<out>/fmus/3.0/cs/x86_64-linux/...``): the FMU, ``<Name>_in.csv`` (if it has inputs),
``<Name>_ref.csv``, ``<Name>_ref.opt`` and ``ReadMe.txt``. The reference result is computed
in a child process (fmpy unloads the FMU library at the end of a simulation, which must not
happen in a process that keeps other FMUs loaded): with plain ``fmpy.simulate_fmu`` from
the input file for FMI 2.0, and with fmpy's ``FMU3Slave`` stepping the FMU and holding each
input row over its step for FMI 3.0 (``simulate_fmu`` refuses array inputs of different
sizes). FMI 3.0 files name arrays as variables, their elements space-separated in one cell
(as fmpy writes them). fmpy's cross-check validator (``validate_test_fmu``) checks each folder.
"""

from __future__ import annotations

import json
import logging
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from .safeio import make_folder, open_new, write_atomic

__all__ = ["INPUT_SIGNALS", "crosscheck_dir", "input_table", "input_table3", "simulate_in_child", "write_crosscheck"]

STOP, STEP = 0.5, 1e-3
TOOL, TOOL_VERSION = "fuzzycosim", "0.1.0"


def INPUT_SIGNALS(name: str, var: str, t: np.ndarray, j: int) -> np.ndarray:  # noqa: N802
    """The documented input signal of input ``var`` (index ``j``) of FMU ``name``."""
    if name == "InvertedPendulum":
        return 0.5 * np.sin(2.0 * t) if var == "force" else 0.1 * np.sin(2.0 * t)
    if name == "TwoLinkArm":
        return (20.0 + 5.0 * np.sin(t)) if var == "tau[1]" else (5.0 * np.cos(t) if var == "tau[2]" else 0 * t)
    if name == "CooperativeRobots":
        # the static holding torques at the default pose, plus a small sinusoid
        hold = (5.198979703, 13.432493359, -16.850184894, 9.375262412, -22.653272674, 15.059298429)
        if var.startswith("tau["):
            return hold[int(var[4:-1]) - 1] + 0.5 * np.sin(2.0 * t + j)
        return 0 * t
    if name == "MotionForceController":
        starts = {"q1": (1.2, 0.95, 0.2), "q1d": (1.2, 0.95, 0.2),
                  "theta": (1.85893952168, -1.967259064822, 0.308319543142, 0.866096344614, 1.983850705965,
                            0.49164560301)}
        stem, _, idx = var.partition("[")
        if stem == "squeeze":
            return 40.0 + 0 * t
        k = int(idx.rstrip("]")) - 1
        return starts[stem][k] + 0.001 * np.sin(t + j) if stem in starts else 0.01 * np.sin(t + j)
    # controllers: desired and measured signals of a tracking run
    base = {"xd": np.sin(t), "xd_dot": np.cos(t), "xd_ddot": -np.sin(t),
            "x": 0.9 * np.sin(t) + 0.05, "x_dot": 0.9 * np.cos(t)}
    stem, _, idx = var.partition("[")
    if stem not in base:  # any other input: a small sinusoid
        return 0.01 * np.sin(t + j)
    k = int(idx.rstrip("]")) if idx else 1
    scale = 0.1 if name in ("FFBController", "FBController") else 1.0
    return scale * base[stem] * (1.0 if k == 1 else 0.5)


#: the cross-check repository's platform folder of each FMI version
PLATFORM = {"2.0": "linux64", "3.0": "x86_64-linux"}


def crosscheck_dir(out: Path, platform: str | None = None, fmi_version: str = "2.0") -> Path:
    """``<out>/fmus/<fmi_version>/cs/<platform>/fuzzycosim/<version>``."""
    return out / "fmus" / fmi_version / "cs" / (platform or PLATFORM[fmi_version]) / TOOL / TOOL_VERSION


def input_table(fmu: Path) -> np.ndarray | None:
    """Structured array (time + every Real input) on the step grid, or None."""
    from fmpy import read_model_description

    md = read_model_description(str(fmu))
    ins = [v.name for v in md.modelVariables if v.causality == "input" and v.type == "Real"]
    if not ins:
        return None
    t = np.round(np.arange(0.0, STOP + STEP / 2, STEP), 12)
    table = np.zeros(t.size, dtype=[("time", float)] + [(n, float) for n in ins])
    table["time"] = t
    for j, n in enumerate(ins):
        table[n] = INPUT_SIGNALS(md.modelName, n, t, j)
    return table


def input_table3(fmu: Path) -> tuple[np.ndarray, dict[str, np.ndarray]] | None:
    """Time grid and ``{variable: values (n, size)}`` of every Float64 input of an FMI 3.0
    FMU (arrays element by element, the same signals as the FMI 2.0 build), or None."""
    from fmpy import read_model_description

    from .fmu import fmi3_elements

    md = read_model_description(str(fmu))
    elements = [e for e in fmi3_elements(md).values() if e.causality == "input" and e.fmi3_type == "Float64"]
    if not elements:
        return None
    t = np.round(np.arange(0.0, STOP + STEP / 2, STEP), 12)
    columns: dict[str, list[np.ndarray]] = {}
    for j, e in enumerate(elements):
        columns.setdefault(e.variable.name, []).append(INPUT_SIGNALS(md.modelName, e.name, t, j))
    return t, {n: np.column_stack(v) for n, v in columns.items()}


def _cell(values: np.ndarray) -> str:
    return " ".join(repr(float(x)) for x in np.atleast_1d(values))


def _write_csv3(path: Path, t: np.ndarray, columns: dict[str, np.ndarray]) -> None:
    with open_new(path, "w", encoding="utf-8") as fh:
        fh.write(",".join(["time", *columns]) + "\n")
        for k in range(t.size):
            fh.write(",".join([repr(float(t[k])), *(_cell(v[k]) for v in columns.values())]) + "\n")


def read_csv3(path: Path) -> tuple[list[str], np.ndarray, list[np.ndarray]]:
    """Columns, time and values ``(n, size)`` per column of an FMI 3.0 deliverable CSV."""
    with open(path, encoding="utf-8") as fh:
        header, *rows = [line.rstrip("\n").split(",") for line in fh if line.strip()]
    t = np.array([float(r[0]) for r in rows])
    cols = [np.array([[float(x) for x in r[j].split()] for r in rows]) for j in range(1, len(header))]
    return header[1:], t, cols


_CHILD3 = """
import sys, numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi3 import FMU3Slave
from fuzzycosim.orchestrator.crosscheck import read_csv3, _write_csv3
fmu, inp, out, stop, step = sys.argv[1], sys.argv[2], sys.argv[3], float(sys.argv[4]), float(sys.argv[5])
md = read_model_description(fmu)
by_name = {v.name: v for v in md.modelVariables}
outs = [v for v in md.modelVariables if v.causality == "output" and v.type in ("Float64", "Int32")]
names, t_in, cols = read_csv3(inp) if inp != "-" else ([], None, [])
ins = [by_name[n] for n in names]
unzip = extract(fmu)
f = FMU3Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
              instanceName="ref")
f.instantiate()
f.enterInitializationMode(startTime=0.0, stopTime=stop)
def put(k):
    for v, c in zip(ins, cols):
        f.setFloat64([v.valueReference], list(c[k]))
def take():
    return [np.array(f.getFloat64([v.valueReference], nValues=int(np.prod(v.shape or (1,)))) if v.type == "Float64"
                     else f.getInt32([v.valueReference], nValues=int(np.prod(v.shape or (1,)))), dtype=float)
            for v in outs]
put(0)
f.exitInitializationMode()
n = int(round(stop / step))
rows = [take()]
for k in range(n):
    put(min(k, len(t_in) - 1) if ins else 0)
    event, terminate, early, last = f.doStep(k * step, step)
    rows.append(take())
    if terminate:
        break
f.terminate(); f.freeInstance()
t = np.round(np.arange(len(rows)) * step, 12)
_write_csv3(out, t, {v.name: np.array([r[j] for r in rows]) for j, v in enumerate(outs)})
"""


_CHILD = """
import sys, numpy as np
from fmpy import read_model_description, simulate_fmu
from fmpy.util import write_csv
fmu, inp, out, stop, step = sys.argv[1], sys.argv[2], sys.argv[3], float(sys.argv[4]), float(sys.argv[5])
kw = {}
if inp != "-":
    kw["input"] = np.genfromtxt(inp, delimiter=",", names=True, deletechars="")
# matrix outputs (names with a comma, "P[1,2]") cannot be CSV column names of the cross-check
outs = [v.name for v in read_model_description(fmu).modelVariables
        if v.causality == "output" and "," not in v.name]
res = simulate_fmu(fmu, stop_time=stop, step_size=step, output_interval=step, output=outs, **kw)
write_csv(out, res)
"""


def simulate_in_child(fmu: Path, in_csv: Path | None, out_csv: Path, fmi_version: str = "2.0") -> None:
    """The reference run of one FMU from an input CSV, in a child process (``fmpy.simulate_fmu``
    for FMI 2.0, fmpy's ``FMU3Slave`` stepped with the inputs held for FMI 3.0)."""
    script = _CHILD if fmi_version == "2.0" else _CHILD3
    proc = subprocess.run(
        [sys.executable, "-c", script, str(fmu), str(in_csv) if in_csv else "-", str(out_csv),
         repr(STOP), repr(STEP)],
        capture_output=True, text=True, timeout=600, check=False,
    )
    if proc.returncode != 0:
        raise RuntimeError(f"fmpy.simulate_fmu of {fmu.name} failed: {proc.stderr.strip()[-500:]}")


def _write_csv(path: Path, table: np.ndarray) -> None:
    names = table.dtype.names
    with open_new(path, "w", encoding="utf-8") as fh:
        fh.write(",".join(names) + "\n")
        for row in table:
            fh.write(",".join(repr(float(row[n])) for n in names) + "\n")


def write_crosscheck(fmu_dir: Path, out: Path, fmi_version: str = "2.0") -> list[dict[str, object]]:
    """Write the deliverables of every FMU in ``fmu_dir`` (FMI 2.0 or 3.0 builds); return one
    report per FMU."""
    from fmpy.cross_check.validate_vendor_repo import validate_test_fmu

    base = crosscheck_dir(out, fmi_version=fmi_version)
    for part in (*reversed(base.relative_to(out).parents), base.relative_to(out)):  # no link on the way
        make_folder(out / part, "cross-check folder")
    reports = []
    fmus = sorted(fmu_dir.glob("*.fmu"))
    progress = logging.getLogger("fuzzycosim.progress")
    progress.info("cross-check (FMI %s): a %g s reference run of each of %d FMUs (a child process each) into %s",
                  fmi_version, STOP, len(fmus), base)
    for i, fmu in enumerate(fmus, 1):
        name = fmu.stem
        t0 = time.perf_counter()
        d = base / name
        if d.is_symlink() or d.is_file():  # a planted link is removed, its target untouched
            d.unlink()
        elif d.exists():
            shutil.rmtree(d)
        make_folder(d, "cross-check folder")
        shutil.copy2(fmu, d / fmu.name)
        in_csv, n_inputs = None, 0
        if fmi_version == "2.0":
            table = input_table(fmu)
            if table is not None:
                in_csv, n_inputs = d / f"{name}_in.csv", len(table.dtype.names) - 1
                _write_csv(in_csv, table)
        else:
            table3 = input_table3(fmu)
            if table3 is not None:
                in_csv, n_inputs = d / f"{name}_in.csv", len(table3[1])
                _write_csv3(in_csv, *table3)
        simulate_in_child(d / fmu.name, in_csv, d / f"{name}_ref.csv", fmi_version)
        with open(d / f"{name}_ref.csv", encoding="utf-8") as fh:
            t_end = float(fh.readlines()[-1].split(",")[0])
        if t_end < STOP - STEP / 2:
            raise RuntimeError(f"{name}: the reference run ended at {t_end:g} s before {STOP:g} s")
        write_atomic(d / f"{name}_ref.opt", f"StepSize,{STEP!r}\nStartTime,0.0\nStopTime,{STOP!r}\nRelTol,1e-06\n")
        how = ("fmpy.simulate_fmu" if fmi_version == "2.0" else
               "fmpy's FMU3Slave (fmi3DoStep at every step; arrays as space-separated values in one cell)")
        write_atomic(
            d / "ReadMe.txt",
            f"{name}: FMI {fmi_version} co-simulation FMU of the fuzzycosim project.\n"
            f"Reference result: {how}, step {STEP} s, stop {STOP} s, inputs from "
            f"{name}_in.csv (held over each step) where present, all outputs recorded at every step.\n"
            "Needs CPython 3.11 with numpy and scipy (see resources/requirements.txt). The binary is the\n"
            "project's own FMU runtime: in a Python host it uses the host's interpreter, in any other host\n"
            "it loads the libpython named in resources/runtime.cfg (no environment variable is needed).\n",
        )
        problems = validate_test_fmu(str(d))
        reports.append({"fmu": name, "dir": str(d), "problems": problems, "inputs": n_inputs})
        progress.info("  [%2d/%d] %-24s %5.1f s  %s", i, len(fmus), name, time.perf_counter() - t0,
                      "ok" if not problems else f"{len(problems)} problem(s)")
    write_atomic(base / "report.json", json.dumps(reports, indent=2) + "\n")
    return reports
