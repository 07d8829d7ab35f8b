"""FMI cross-check deliverables for every built FMU (``fuzzycosim crosscheck``).

For each FMU the command writes, in the layout of the FMI cross-check repository
(``<out>/fmus/2.0/cs/<platform>/fuzzycosim/<version>/<Name>/``): the FMU, ``<Name>_in.csv``
(if it has inputs), ``<Name>_ref.csv``, ``<Name>_ref.opt`` and ``ReadMe.txt``. The
reference result is computed with plain ``fmpy.simulate_fmu`` from the input file, in a
child process (fmpy unloads the FMU library at the end of a simulation, which must not
happen in a process that keeps pythonfmu FMUs loaded). fmpy's cross-check validator
(``validate_test_fmu``) checks each folder.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

__all__ = ["INPUT_SIGNALS", "crosscheck_dir", "input_table", "simulate_in_child", "write_crosscheck"]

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


def crosscheck_dir(out: Path, platform: str = "linux64") -> Path:
    """``<out>/fmus/2.0/cs/<platform>/fuzzycosim/<version>``."""
    return out / "fmus" / "2.0" / "cs" / platform / TOOL / TOOL_VERSION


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


def simulate_in_child(fmu: Path, in_csv: Path | None, out_csv: Path) -> None:
    """``fmpy.simulate_fmu`` of one FMU from an input CSV, in a child process."""
    proc = subprocess.run(
        [sys.executable, "-c", _CHILD, str(fmu), str(in_csv) if in_csv else "-", str(out_csv),
         repr(STOP), repr(STEP)],
        capture_output=True, text=True, timeout=600, check=False,
    )
    if proc.returncode != 0:
        raise RuntimeError(f"fmpy.simulate_fmu of {fmu.name} failed: {proc.stderr.strip()[-500:]}")


def _write_csv(path: Path, table: np.ndarray) -> None:
    names = table.dtype.names
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(",".join(names) + "\n")
        for row in table:
            fh.write(",".join(repr(float(row[n])) for n in names) + "\n")


def write_crosscheck(fmu_dir: Path, out: Path) -> list[dict[str, object]]:
    """Write the deliverables of every FMU in ``fmu_dir``; return one report per FMU."""
    from fmpy.cross_check.validate_vendor_repo import validate_test_fmu

    base = crosscheck_dir(out)
    reports = []
    for fmu in sorted(fmu_dir.glob("*.fmu")):
        name = fmu.stem
        d = base / name
        if d.exists():
            shutil.rmtree(d)
        d.mkdir(parents=True)
        shutil.copy2(fmu, d / fmu.name)
        table = input_table(fmu)
        in_csv = None
        if table is not None:
            in_csv = d / f"{name}_in.csv"
            _write_csv(in_csv, table)
        simulate_in_child(d / fmu.name, in_csv, d / f"{name}_ref.csv")
        t_end = float(np.genfromtxt(d / f"{name}_ref.csv", delimiter=",", skip_header=1)[-1, 0])
        if t_end < STOP - STEP / 2:
            raise RuntimeError(f"{name}: the reference run ended at {t_end:g} s before {STOP:g} s")
        (d / f"{name}_ref.opt").write_text(
            f"StepSize,{STEP!r}\nStartTime,0.0\nStopTime,{STOP!r}\nRelTol,1e-06\n", encoding="utf-8"
        )
        (d / "ReadMe.txt").write_text(
            f"{name}: FMI 2.0 co-simulation FMU of the fuzzycosim project.\n"
            f"Reference result: fmpy.simulate_fmu, step {STEP} s, stop {STOP} s, inputs from "
            f"{name}_in.csv (held over each step) where present, all outputs recorded at every step.\n"
            "Needs CPython 3.11 with numpy and scipy (see resources/requirements.txt). The binary is the\n"
            "project's own FMU runtime: in a Python host it uses the host's interpreter, in any other host\n"
            "it loads the libpython named in resources/runtime.cfg (no environment variable is needed).\n",
            encoding="utf-8",
        )
        problems = validate_test_fmu(str(d))
        reports.append({"fmu": name, "dir": str(d), "problems": problems,
                        "inputs": 0 if table is None else len(table.dtype.names) - 1})
    (base / "report.json").write_text(json.dumps(reports, indent=2) + "\n")
    return reports

