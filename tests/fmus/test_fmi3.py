"""FMI 3.0 export: every component as an FMI 3.0 co-simulation FMU from its one slave class.

The FMI 3.0 FMUs (``build/fmus/3.0``) validate without a message in fmpy, simulate in fmpy,
and give bit-for-bit the trajectories of their FMI 2.0 builds for the same inputs; arrays
map to the FMI 2.0 scalars; the state round trip and invalid calls behave as the standard
asks.
"""

from __future__ import annotations

import re
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

from fuzzycosim.cli import fmi_versions, main
from fuzzycosim.fmus.builder import FMI3_SUBDIR, build_all, discover_sources, model_description_xml
from fuzzycosim.orchestrator.ssp import safe_extract

ROOT = Path(__file__).resolve().parents[2]
FMU_NAMES = sorted(s.name for s in discover_sources())
#: constant parts of the inputs: the cooperative robots need their static holding torques
OFFSETS = {"CooperativeRobots": [5.198979703, 13.432493359, -16.850184894, 9.375262412, -22.653272674,
                                 15.059298429] + [0.0] * 9}
STOP, H = 0.2, 1e-3


@pytest.fixture(scope="module")
def fmu3_paths() -> dict[str, Path]:
    """``{name: path}`` of every FMI 3.0 FMU (built incrementally into build/fmus/3.0)."""
    results = build_all(ROOT / "build" / "fmus" / FMI3_SUBDIR, fmi_version="3.0")
    return {r.name: r.path for r in results}


def test_seventeen_components() -> None:
    assert len(FMU_NAMES) == 17


@pytest.mark.parametrize("name", FMU_NAMES)
def test_fmi3_fmu_validates(fmu3_paths: dict[str, Path], name: str) -> None:
    """fmpy's validation (schema, names, model structure, start values, units): no message."""
    assert validate_fmu(str(fmu3_paths[name])) == []
    md = fmpy.read_model_description(str(fmu3_paths[name]))
    assert md.fmiVersion == "3.0"
    assert md.coSimulation is not None and md.modelExchange is None
    with zipfile.ZipFile(fmu3_paths[name]) as zf:
        names = set(zf.namelist())
    assert f"binaries/x86_64-linux/{name}.so" in names
    assert not any(n.startswith("binaries/linux64/") for n in names)


def test_arrays_are_the_fmi2_scalars(fmu3_paths: dict[str, Path], fmu_paths: dict[str, Path]) -> None:
    """Every FMI 2.0 scalar ``K[i,j]`` is an entry of one FMI 3.0 array ``K`` (row-major), at the
    array's value reference plus its flat index; scalars keep name and value reference."""
    n_arrays = 0
    for name in FMU_NAMES:
        md2 = fmpy.read_model_description(str(fmu_paths[name]))
        md3 = fmpy.read_model_description(str(fmu3_paths[name]))
        scalars = {v.name: v for v in md2.modelVariables}
        covered = set()
        for v in md3.modelVariables:
            if v.causality == "independent":
                assert v.name == "time" and v.valueReference == len(md2.modelVariables)
                continue
            if not v.dimensions:
                s = scalars[v.name]
                assert (s.valueReference, s.causality, s.variability) == (v.valueReference, v.causality,
                                                                            v.variability)
                covered.add(v.name)
                continue
            n_arrays += 1
            shape = tuple(int(d.start) for d in v.dimensions)
            starts = [float(x) for x in str(v.start).split()] if v.start is not None else None
            for flat, index in enumerate(np.ndindex(shape)):
                s = scalars[f"{v.name}[{','.join(str(i + 1) for i in index)}]"]
                assert s.valueReference == v.valueReference + flat
                assert s.causality == v.causality and s.unit == v.unit
                if starts is not None:
                    assert float(s.start) == starts[flat]
                covered.add(s.name)
        assert covered == set(scalars), name
    assert n_arrays > 50


def test_fmi2_description_unchanged_by_fmi3_export() -> None:
    """The FMI 2.0 model description has scalar variables only, as before."""
    src = next(s for s in discover_sources() if s.name == "FFBController")
    xml = model_description_xml(src, "0" * 64).decode()
    assert 'fmiVersion="2.0"' in xml and "<Dimension" not in xml and 'name="K[1,1]"' in xml


def _inputs(time: float, n: int, offsets: list[float]) -> list[float]:
    """The flattened inputs at ``time``: input k = offset + 0.01 sin(3 t + k)."""
    return [offsets[k] + 0.01 * np.sin(3 * time + k) for k in range(n)]


@pytest.mark.parametrize("name", FMU_NAMES)
def test_fmi2_and_fmi3_trajectories_equal(fmu3_paths: dict[str, Path], fmu_paths: dict[str, Path],
                                          name: str) -> None:
    """fmpy.simulate_fmu of both builds with the same inputs (set after every step by the
    step_finished callback, through fmi2SetReal and fmi3SetFloat64 on the arrays): every
    output equal bit for bit."""
    md2 = fmpy.read_model_description(str(fmu_paths[name]))
    md3 = fmpy.read_model_description(str(fmu3_paths[name]))
    ins2 = sorted((v for v in md2.modelVariables if v.causality == "input"), key=lambda v: v.valueReference)
    ins3 = sorted((v for v in md3.modelVariables if v.causality == "input"), key=lambda v: v.valueReference)
    n_in = len(ins2)
    assert sum(int(np.prod(v.shape)) if v.shape else 1 for v in ins3) == n_in
    offsets = OFFSETS.get(name, [0.0] * n_in)
    vrs2, vrs3 = [v.valueReference for v in ins2], [v.valueReference for v in ins3]

    def feed2(time: float, recorder: fmpy.simulation.Recorder) -> bool:
        if n_in:
            recorder.fmu.setReal(vrs2, _inputs(time, n_in, offsets))
        return True

    def feed3(time: float, recorder: fmpy.simulation.Recorder) -> bool:
        if n_in:
            recorder.fmu.setFloat64(vrs3, _inputs(time, n_in, offsets))
        return True

    kwargs = dict(stop_time=STOP, step_size=H, output_interval=H)
    r2 = fmpy.simulate_fmu(str(fmu_paths[name]), step_finished=feed2, **kwargs)
    r3 = fmpy.simulate_fmu(str(fmu3_paths[name]), step_finished=feed3, **kwargs)
    assert len(r2) == len(r3) > 100
    a = np.column_stack([r2[n] for n in r2.dtype.names[1:]])
    b = np.column_stack([r3[n].reshape(len(r3), -1) for n in r3.dtype.names[1:]])
    assert a.shape == b.shape
    assert np.all(np.isfinite(a))
    assert a.tobytes() == b.tobytes(), f"max difference {np.max(np.abs(a - b))}"


@pytest.fixture(scope="module")
def slave3(fmu3_paths: dict[str, Path], tmp_path_factory: pytest.TempPathFactory):  # noqa: ANN201
    """An initialized fmpy FMI 3.0 instance of TwoLinkArm, its model description and a value-reference map."""
    path = fmu3_paths["TwoLinkArm"]
    unzip = safe_extract(path, tmp_path_factory.mktemp("fmi3") / "TwoLinkArm")
    md = fmpy.read_model_description(str(path))
    fmu = FMU3Slave(guid=md.guid, unzipDirectory=str(unzip), modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="fmi3test")
    fmu.instantiate()
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    vr = {v.name: v for v in md.modelVariables}
    yield fmu, md, vr
    fmu.terminate()
    fmu.freeInstance()


def test_state_round_trip(slave3) -> None:  # noqa: ANN001
    """Get, serialize, step, deserialize, set, step: the same outputs bit for bit."""
    fmu, _, vr = slave3
    tau, q = vr["tau"].valueReference, vr["q_true"].valueReference
    t = 0.0
    for _ in range(20):
        fmu.setFloat64([tau], [0.3, -0.2])
        fmu.doStep(t, H)
        t += H
    state = fmu.getFMUState()
    blob = fmu.serializeFMUState(state)
    assert len(blob) > 100

    def run(t0: float) -> list[list[float]]:
        out = []
        for k in range(10):
            fmu.setFloat64([tau], [0.3 + k * 0.01, -0.2])
            fmu.doStep(t0 + k * H, H)
            out.append(fmu.getFloat64([q], nValues=2))
        return out

    first = run(t)
    restored = fmu.deserializeFMUState(blob)
    fmu.setFMUState(restored)
    assert run(t) == first
    fmu.setFMUState(state)
    assert run(t) == first
    fmu.freeFMUState(state)
    fmu.freeFMUState(restored)


def test_invalid_calls_are_errors_and_harmless(slave3) -> None:  # noqa: ANN001
    """A value reference that is no variable, a wrong nValues, the wrong type: fmi3Error (an
    exception in fmpy), and the instance goes on."""
    from fmpy.fmi1 import FMICallException

    fmu, md, vr = slave3
    tau, q, seed = vr["tau"].valueReference, vr["q_true"].valueReference, vr["seed"].valueReference
    with pytest.raises(FMICallException):
        fmu.getFloat64([99999])
    with pytest.raises(FMICallException):
        fmu.setFloat64([99999], [1.0])
    with pytest.raises(FMICallException):
        fmu.getFloat64([tau], nValues=3)
    with pytest.raises(FMICallException):
        fmu.getFloat64([tau + 1])  # inside the array tau
    with pytest.raises(FMICallException):
        fmu.getInt32([tau], nValues=2)
    with pytest.raises(FMICallException):
        fmu.setFloat64([q], [0.0, 0.0])  # an output
    with pytest.raises(FMICallException):
        fmu.getFloat32([tau], nValues=2)
    assert fmu.getInt32([seed]) == [1]
    time_vr = vr["time"].valueReference
    fmu.doStep(1.0, H)
    assert fmu.getFloat64([time_vr]) == [1.0 + H]
    assert len(fmu.getFloat64([time_vr, tau, q], nValues=5)) == 5


def test_cli_fmi_option(tmp_path: Path, fmu3_paths: dict[str, Path], capsys: pytest.CaptureFixture[str]) -> None:
    """``build --fmi 3`` writes OUT/fmus/3.0 and validates each FMU (up to date here: the
    FMUs of build/fmus/3.0 copied in); the option's forms."""
    assert fmi_versions("2") == ["2.0"] and fmi_versions("3") == ["3.0"]
    assert fmi_versions("2,3") == fmi_versions("both") == ["2.0", "3.0"]
    assert fmi_versions("3.0,2") == ["3.0", "2.0"]
    target = tmp_path / "fmus" / FMI3_SUBDIR
    target.mkdir(parents=True)
    for path in fmu3_paths.values():
        (target / path.name).write_bytes(path.read_bytes())
    assert main(["build", "--fmi", "3", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    lines = [ln for ln in out.splitlines() if ln.strip()]
    assert len(lines) == 17
    assert all(re.search(r"up to date .*3\.0/\w+\.fmu  validation: no message$", ln) for ln in lines), out
    assert not (tmp_path / "systems").exists()
    with pytest.raises(SystemExit):
        main(["build", "--fmi", "4"])


@pytest.fixture(scope="module")
def faulty3(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The Faulty test FMU (``tests/fmus/faulty``) as an FMI 3.0 FMU, unzipped."""
    import importlib.util

    from fuzzycosim.fmus.builder import FmuSource, build_fmu

    here = Path(__file__).resolve().parent
    spec = importlib.util.spec_from_file_location("faulty_model3", here / "faulty" / "model.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    out = tmp_path_factory.mktemp("faulty3")
    path = build_fmu(FmuSource("faulty", module.FaultySlave, here / "faulty"), out, fmi_version="3.0").path
    assert validate_fmu(str(path)) == []
    return path


def _faulty_instance(path: Path, messages: list[tuple[int, str, str]], categories: list[str] | None = None):  # noqa: ANN202
    import tempfile

    md = fmpy.read_model_description(str(path))
    unzip = safe_extract(path, Path(tempfile.mkdtemp(dir=path.parent)) / "faulty")

    def log(env, status, category, message) -> None:  # noqa: ANN001
        messages.append((int(status), category.decode(), message.decode()))

    fmu = FMU3Slave(guid=md.guid, unzipDirectory=str(unzip), modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="faulty")
    fmu.instantiate(loggingOn=True, logMessage=log)
    if categories is not None:
        fmu.setDebugLogging(True, categories)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    vr = {v.name: v.valueReference for v in md.modelVariables}
    return fmu, vr


def test_stop_request_is_terminate_simulation(faulty3: Path) -> None:
    """A step after which the slave asks to stop: fmi3OK with terminateSimulation and the
    step's end as lastSuccessfulTime; the message arrives with category logAll."""
    messages: list[tuple[int, str, str]] = []
    fmu, vr = _faulty_instance(faulty3, messages)
    fmu.setFloat64([vr["x"]], [5.0])
    event, terminate, early, last = fmu.doStep(0.5, 0.25)
    assert (event, terminate, early, last) == (False, True, False, 0.75)
    assert fmu.getFloat64([vr["v"]], nValues=3) == [5.0, 10.0, 15.0]
    assert any(c == "logAll" and "asks to end the simulation at t = 0.75 s" in m for _, c, m in messages)
    fmu.terminate()
    fmu.freeInstance()


def test_categories_filter_messages(faulty3: Path) -> None:
    """With only logStatusError enabled, the stop request's logAll message stays out."""
    messages: list[tuple[int, str, str]] = []
    fmu, vr = _faulty_instance(faulty3, messages, ["logStatusError"])
    fmu.setFloat64([vr["x"]], [5.0])
    assert fmu.doStep(0.0, 1e-3)[1] is True
    assert not any(c == "logAll" for _, c, _ in messages)
    fmu.terminate()
    fmu.freeInstance()


def test_discard_then_exception_is_error(faulty3: Path) -> None:
    """A refused step (NaN input) is fmi3Discard and the instance steps on; an exception in the
    step is fmi3Error with type, message and frame in the log, passed as it is (FMI 3.0
    messages are no format strings)."""
    from fmpy.fmi1 import FMICallException

    messages: list[tuple[int, str, str]] = []
    fmu, vr = _faulty_instance(faulty3, messages)
    fmu.setFloat64([vr["x"]], [float("nan")])
    with pytest.raises(FMICallException) as info:
        fmu.doStep(0.0, 1e-3)
    assert info.value.status == 2  # fmi3Discard
    assert any("input x = nan is not finite" in m for _, _, m in messages)
    fmu.setFloat64([vr["x"]], [1.0])
    assert fmu.doStep(0.0, 1e-3) == (False, False, False, 1e-3)
    fmu.setFloat64([vr["x"]], [13.0])
    with pytest.raises(FMICallException) as info:
        fmu.doStep(1e-3, 1e-3)
    assert info.value.status == 3  # fmi3Error
    assert (3, "logStatusError",
            "fmi3DoStep: ZeroDivisionError: float division by zero (at model.py:16 in _divide)") in messages
    fmu.freeInstance()
