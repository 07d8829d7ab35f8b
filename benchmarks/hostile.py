"""Hostile-input harness: every FMU fed NaN, infinities, absurd magnitudes, invalid
parameters, zero and negative steps, and calls out of order.

Each case must end in a non-OK FMI status and a log message naming the cause; the host
process must neither crash nor hang (each FMU's cases run in a child process with a
timeout). Then the file and command-line corpus of :mod:`benchmarks.hostile_files` (hostile
system files, archives, options and signals), one line per case with its time and peak
memory. Run ``python -m benchmarks.hostile [--fmus|--files] [FMU_DIR]``; it prints
``N cases, N passed`` (FMUs) and ``N file and command-line cases, N held``; the exit
status is 0 only if all held.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

__all__ = ["cases_for", "main", "run_fmu_cases"]

ROOT = Path(__file__).resolve().parent.parent

Case = tuple[str, Callable[..., None], str]  # (name, action(inst), word the log must contain)


class _Held(Exception):  # noqa: N818 - an outcome
    """Raised by a case whose calls must all succeed, once they did."""


def _fresh(img, tag: str):  # noqa: ANN001, ANN202
    from fuzzycosim.orchestrator.fmu import FmuInstance

    inst = FmuInstance(f"hostile_{tag}", img)
    inst.instantiate()
    inst.setup_experiment(0.0, None)
    return inst


def cases_for(img) -> list[tuple[str, Callable, str]]:  # noqa: ANN001
    """The cases for one FMU image (fmpy model description inside)."""
    md = img.md
    ins = [v for v in md.modelVariables if v.causality == "input" and v.type == "Real"]
    params = [v for v in md.modelVariables if v.causality == "parameter"]
    outs = [v for v in md.modelVariables if v.causality == "output"]
    cases: list[tuple[str, Callable, str]] = []

    def bad_input(var: str, value: float) -> Callable:
        def act(inst) -> None:  # noqa: ANN001
            inst.enter_initialization_mode()
            inst.exit_initialization_mode()
            inst.do_step(0.0, 1e-3)  # a valid step first
            inst.make_real_port([var], "hostile").write([value])
            inst.do_step(1e-3, 1e-3)
        return act

    for v in ins:
        for value in (math.nan, math.inf, -math.inf, 1e300):
            cases.append((f"input {v.name} = {value!r}", bad_input(v.name, value), v.name))

    def bad_param(var: str, value: float) -> Callable:
        def act(inst) -> None:  # noqa: ANN001
            inst.enter_initialization_mode()
            inst.set_start(var, value, "hostile")
            inst.exit_initialization_mode()
        return act

    for v in params:
        values = (math.nan, math.inf, 1e300) if v.type == "Real" else (-1, 2**31 - 1 + 1e9)
        for value in values:
            if v.type == "Integer" and not float(value).is_integer():
                continue
            cases.append((f"parameter {v.name} = {value!r}", bad_param(v.name, value), v.name))

    def bad_step(h: float) -> Callable:
        def act(inst) -> None:  # noqa: ANN001
            inst.enter_initialization_mode()
            inst.exit_initialization_mode()
            inst.do_step(0.0, h)
        return act

    for h in (0.0, -1e-3, math.nan):
        cases.append((f"step size {h!r}", bad_step(h), "invalid step"))

    def step_before_init(inst) -> None:  # noqa: ANN001
        inst.do_step(0.0, 1e-3)

    def exit_without_enter(inst) -> None:  # noqa: ANN001
        inst.exit_initialization_mode()

    def enter_twice(inst) -> None:  # noqa: ANN001
        inst.enter_initialization_mode()
        inst.enter_initialization_mode()

    def set_output(inst) -> None:  # noqa: ANN001
        inst.enter_initialization_mode()
        inst.make_real_port([outs[0].name], "hostile").write([1.0])

    def unknown_vr(inst) -> None:  # noqa: ANN001
        import ctypes

        inst.enter_initialization_mode()  # FMI 2.0 allows fmi2GetReal from initialization mode on
        f = inst._fmu
        vr = (ctypes.c_uint * 1)(len(md.modelVariables) + 10)
        buf = (ctypes.c_double * 1)()
        inst._call("fmi2GetReal", f.fmi2GetReal, f.component, vr, 1, buf)

    def fixed_after_init(inst) -> None:  # noqa: ANN001
        inst.enter_initialization_mode()
        inst.exit_initialization_mode()
        real = next(p for p in params if p.type == "Real")
        inst.set_start(real.name, float(real.start), "hostile")

    def step_after_terminate(inst) -> None:  # noqa: ANN001
        inst.enter_initialization_mode()
        inst.exit_initialization_mode()
        inst._call("fmi2Terminate", inst._fmu.terminate)
        inst.do_step(0.0, 1e-3)

    def state_before_init(inst) -> None:  # noqa: ANN001
        """Allowed by FMI 2.0 (state 'instantiated'): must succeed, restore and re-initialize."""
        state = inst.get_state()
        inst.enter_initialization_mode()
        inst.exit_initialization_mode()
        inst.do_step(0.0, 1e-3)
        inst.set_state(state)
        inst.enter_initialization_mode()
        inst.exit_initialization_mode()
        inst.do_step(0.0, 1e-3)
        inst.free_state(state)
        raise _Held("fmi2GetFMUstate before initialization")

    cases += [
        ("fmi2GetFMUstate before initialization, restored, initialized again", state_before_init, "held"),
        ("fmi2DoStep before initialization", step_before_init, "initialization has not begun"),
        ("fmi2ExitInitializationMode without enter", exit_without_enter,
         "fmi2ExitInitializationMode: not allowed while the instance is instantiated"),
        ("fmi2EnterInitializationMode twice", enter_twice, "not allowed while the instance is in initialization mode"),
        ("fmi2SetReal on an output", set_output, "cannot be set"),
        ("fmi2GetReal of an unknown value reference", unknown_vr, "does not exist"),
        ("fmi2SetReal of a fixed parameter after initialization", fixed_after_init, "fixed"),
        ("fmi2DoStep after fmi2Terminate", step_after_terminate, "not allowed while the instance is terminated"),
    ]
    return cases


def run_fmu_cases(fmu: Path) -> dict:
    """Run every case of one FMU in this process; return counts and failures."""
    from fuzzycosim.orchestrator.errors import FMUError, SystemStructureError
    from fuzzycosim.orchestrator.fmu import load_image

    img = load_image(fmu)
    results = {"fmu": img.md.modelName, "tried": 0, "passed": 0, "failures": []}
    for i, (name, act, word) in enumerate(cases_for(img)):
        results["tried"] += 1
        inst = _fresh(img, f"{img.md.modelName}_{i}")
        ok, why = False, "the call succeeded"
        try:
            act(inst)
        except FMUError as exc:
            logged = " ".join(inst.log)
            ok = exc.status >= 2 and word in logged
            why = f"status {exc.status}, log {'names' if word in logged else 'does not name'} {word!r}"
        except _Held:  # a case whose calls are allowed: it held if it got here
            ok, why = True, "held"
        except SystemStructureError as exc:  # refused by the master before the FMU sees it (FMI Integer range)
            ok = word in str(exc)
            why = f"refused by the master: {exc}"
        if ok:
            results["passed"] += 1
        else:
            results["failures"].append(f"{name}: {why}")
        try:
            inst.terminate()
        except FMUError:
            pass
        inst.free()
    return results


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if args and args[0] == "--one":
        print(json.dumps(run_fmu_cases(Path(args[1]))))
        sys.stdout.flush()
        return 0
    part = "all"
    if args and args[0] in ("--fmus", "--files"):
        part, args = args[0][2:], args[1:]
    fmu_dir = Path(args[0]) if args else ROOT / "build" / "fmus"
    ok = True
    if part in ("all", "fmus"):
        ok = _fmu_part(fmu_dir) and ok
    if part in ("all", "files"):
        ok = _file_part(fmu_dir.parent) and ok
    return 0 if ok else 1


def _file_part(build: Path) -> bool:
    """The command-line and file corpus (:mod:`benchmarks.hostile_files`)."""
    import tempfile

    from benchmarks.hostile_files import CASES, make_context, run_case

    ctx = make_context(build)
    held = 0
    with tempfile.TemporaryDirectory(prefix="fcs-hostile-") as root:
        for case in CASES:
            o = run_case(case, ctx, Path(root))
            held += o.held
            mark = "held" if o.held else "FAILED"
            print(f"{mark:6s} {case.kind:11s} {o.seconds:5.1f} s {o.peak_rss_mb:5.0f} MB  {case.name}"
                  + ("" if o.held else f": {'; '.join(o.reasons)}"))
    print(f"{len(CASES)} file and command-line cases, {held} held")
    return held == len(CASES)


def _fmu_part(fmu_dir: Path) -> bool:
    tried = passed = 0
    bad = []
    for fmu in sorted(fmu_dir.glob("*.fmu")):
        try:
            proc = subprocess.run([sys.executable, "-m", "benchmarks.hostile", "--one", str(fmu)],
                                  capture_output=True, text=True, timeout=300, cwd=str(ROOT), check=False)
        except subprocess.TimeoutExpired:
            print(f"{fmu.stem:22s} HANG (no answer in 300 s)")
            bad.append(fmu.stem)
            continue
        if proc.returncode != 0 or not proc.stdout.strip():
            print(f"{fmu.stem:22s} CRASH (exit status {proc.returncode}): {proc.stderr.strip()[-300:]}")
            bad.append(fmu.stem)
            continue
        res = json.loads(proc.stdout.strip().splitlines()[-1])
        tried += res["tried"]
        passed += res["passed"]
        print(f"{fmu.stem:22s} {res['passed']}/{res['tried']} cases passed")
        for f in res["failures"]:
            print(f"    FAILED {f}")
        if res["failures"]:
            bad.append(fmu.stem)
    print(f"{tried} cases, {passed} passed")
    return not bad and tried == passed


if __name__ == "__main__":
    sys.exit(main())
