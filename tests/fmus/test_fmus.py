"""Each FMU alone, driven through fmpy (FMI 2.0 co-simulation) in this process.

The FMUs' binary is the project's own runtime (``fmus/runtime``): instances are freed
and libraries unloaded as in any host (``FmuInstance.free``, ``fmpy.simulate_fmu``).
"""

from __future__ import annotations

import math
import zipfile
from collections.abc import Callable, Iterator
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import (
    FMU2Slave,
    defaultCallbacks,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.validation import validate_fmu
from scipy.integrate import solve_ivp

from fuzzycosim.controllers import (
    AdaptiveFuzzyConfig,
    AdaptiveFuzzyController,
    GaussianPartition,
    ProductRuleBase,
)
from fuzzycosim.fmus.inverted_pendulum.dynamics import PendulumParams, rhs
from fuzzycosim.orchestrator.errors import FMUError
from fuzzycosim.orchestrator.fmu import FmuInstance, load_image

#: Reals that declare no unit (NO_UNIT): a signal generator's commands take the unit of what
#: they feed; every other Real declares one
UNITLESS = {"ReferenceGenerator": ("offset", "amplitude", "y", "dy", "ddy")}

FMU_NAMES = ["InvertedPendulum", "ReferenceGenerator", "FFBController", "FBController",
             "TwoLinkArm", "ArmFFBController", "ArmFBController", "TSFFAController",
             "CooperativeRobots", "ObjectReference", "MotionForceController",
             "DiffDriveCar", "CarSensors", "CarEKF", "CarKinematicController", "CarTorqueController",
             "UnicycleReference"]
CONTROLLERS = ["FFBController", "FBController"]
CONTROLLER_INPUTS = ["xd[1]", "xd_dot[1]", "xd_ddot[1]", "x[1]", "x_dot[1]"]
# one input per FMU that has inputs
NUMERIC_INPUT = {"InvertedPendulum": "force", "FFBController": "x[1]", "FBController": "x[1]",
                 "TwoLinkArm": "tau[1]", "ArmFFBController": "x[2]", "ArmFBController": "x_dot[1]",
                 "TSFFAController": "xd[1]", "CooperativeRobots": "tau[3]",
                 "MotionForceController": "lambda_I[2]", "DiffDriveCar": "tau[2]", "CarSensors": "eta[1]",
                 "CarEKF": "z[3]", "CarKinematicController": "qr[2]", "CarTorqueController": "eta_c[1]"}
H = 1e-3

# Keep every instance (and hence its logger callback) alive for the whole session:
# fmpy's logger proxy keeps a pointer to the most recently registered callback.
_ALIVE: list[FmuInstance] = []


# ---------------------------------------------------------------------- helpers
@pytest.fixture
def new(fmu_paths: dict[str, Path]) -> Iterator[Callable[..., FmuInstance]]:
    """Factory: an instance in initialization mode with ``params`` set; freed at teardown."""
    made: list[FmuInstance] = []

    def factory(
        name: str, params: dict[str, float] | None = None, instance: str | None = None
    ) -> FmuInstance:
        inst = FmuInstance(instance or f"{name}_{len(_ALIVE)}", load_image(fmu_paths[name]))
        _ALIVE.append(inst)
        made.append(inst)
        inst.instantiate()
        inst.setup_experiment(0.0, None)
        inst.enter_initialization_mode()
        for k, v in (params or {}).items():
            inst.set_start(k, v, "test")
        return inst

    yield factory
    for inst in made:
        # fmi2FreeInstance only (the library stays loaded); never for an instance whose
        # initialization failed: see test_free_after_failed_initialization
        if not getattr(inst, "init_failed", False):
            inst.free()


def initialized(
    new: Callable[..., FmuInstance], name: str, params: dict[str, float] | None = None
) -> FmuInstance:
    inst = new(name, params)
    inst.exit_initialization_mode()
    return inst


def output_names(inst: FmuInstance) -> list[str]:
    return [v.name for v in inst.image.md.modelVariables if v.causality == "output"]


def input_names(inst: FmuInstance) -> list[str]:
    return [v.name for v in inst.image.md.modelVariables if v.causality == "input"]


def drive(k: int) -> list[float]:
    """Deterministic controller inputs at step k (xd, xd', xd'', x, x')."""
    return [
        0.05 * math.sin(0.01 * k),
        0.05 * math.cos(0.01 * k),
        -0.05 * math.sin(0.01 * k),
        0.01 * math.sin(k),
        0.02 * math.cos(k),
    ]


def md_xml(path: Path) -> ElementTree.Element:
    with zipfile.ZipFile(path) as z:
        return ElementTree.fromstring(z.read("modelDescription.xml"))


def start_values(path: Path) -> dict[str, float]:
    md = read_model_description(str(path))
    return {v.name: float(v.start) for v in md.modelVariables if v.causality == "parameter"}


def controller_from_starts(name: str, starts: dict[str, float]) -> AdaptiveFuzzyController:
    """The plain controller built like fmus.common.adaptive_fuzzy_slave does."""
    cfg = AdaptiveFuzzyConfig(
        mode="ffb" if name == "FFBController" else "fb",
        m=1,
        Lam=np.array([[starts["Lam[1,1]"]]]),
        K=np.array([[starts["K[1,1]"]]]),
        psi=starts["psi"],
        rho2=starts["rho2"],
        gamma_f=starts["gamma_f"],
        gamma_g=starts["gamma_g"],
        theta_bar_f=starts["theta_bar_f"],
        eps_f=starts["eps_f"],
        theta_bar_g=starts["theta_bar_g"],
        eps_g=starts["eps_g"],
        g_min=starts["g_min"],
        G0=np.array([[starts["G0[1,1]"]]]),
    )
    parts = []
    for i in (1, 2):
        n = sum(1 for k in starts if k.startswith(f"z{i}_centers["))
        centers = tuple(starts[f"z{i}_centers[{j}]"] for j in range(1, n + 1))
        parts.append(GaussianPartition(centers, starts[f"z{i}_sigma"], name=f"z{i}"))
    return AdaptiveFuzzyController(cfg, ProductRuleBase(parts))


# ---------------------------------------------------------------------- 1. description
@pytest.mark.parametrize("name", FMU_NAMES)
def test_validate_fmu_no_message(fmu_paths: dict[str, Path], name: str) -> None:
    assert validate_fmu(str(fmu_paths[name])) == []


@pytest.mark.parametrize("name", FMU_NAMES)
def test_extract_contains_linux_binary(
    fmu_paths: dict[str, Path], name: str, tmp_path: Path
) -> None:
    # extraction only; the binary is not loaded from this folder
    unzip = Path(extract(str(fmu_paths[name]), str(tmp_path / "unzip")))
    assert (unzip / "modelDescription.xml").is_file()
    assert (unzip / "binaries" / "linux64" / f"{name}.so").is_file()


@pytest.mark.parametrize("name", FMU_NAMES)
def test_model_description_metadata(fmu_paths: dict[str, Path], name: str) -> None:
    path = fmu_paths[name]
    md = read_model_description(str(path))
    assert md.fmiVersion == "2.0"
    assert md.coSimulation is not None
    assert md.coSimulation.modelIdentifier == name
    assert md.defaultExperiment is not None
    assert md.defaultExperiment.stopTime is not None
    assert md.defaultExperiment.stepSize is not None

    root = md_xml(path)
    svs = root.find("ModelVariables").findall("ScalarVariable")
    assert svs
    for sv in svs:
        vname = sv.get("name")
        # explicit causality and variability, a description
        assert sv.get("causality") in ("parameter", "input", "output"), vname
        assert sv.get("variability") in ("fixed", "tunable", "continuous", "discrete"), vname
        assert sv.get("description"), f"{vname} has no description"
        real = sv.find("Real")
        if real is not None:
            unitless = vname.split("[")[0] in UNITLESS.get(name, ())
            assert bool(real.get("unit")) != unitless, f"Real {vname}: unit {real.get('unit')!r}"

    # units used are defined
    defined = {u.name for u in md.unitDefinitions}
    for v in md.modelVariables:
        if v.type == "Real" and v.unit is not None:
            assert v.unit in defined, v.name

    outputs = [v for v in md.modelVariables if v.causality == "output"]
    assert outputs
    assert {u.variable.name for u in md.outputs} == {v.name for v in outputs}
    assert {v.name for v in outputs} <= {u.variable.name for u in md.initialUnknowns}


def test_plant_outputs_have_no_direct_feedthrough(fmu_paths: dict[str, Path]) -> None:
    md = read_model_description(str(fmu_paths["InvertedPendulum"]))
    assert {u.variable.name for u in md.outputs} == {"angle", "angular_velocity"}
    for u in md.outputs:
        assert u.dependencies is not None  # attribute present ...
        assert u.dependencies == []  # ... and empty


@pytest.mark.parametrize("name", CONTROLLERS)
def test_controller_outputs_depend_on_inputs(fmu_paths: dict[str, Path], name: str) -> None:
    md = read_model_description(str(fmu_paths[name]))
    inputs = {v.name for v in md.modelVariables if v.causality == "input"}
    assert inputs == set(CONTROLLER_INPUTS)
    for u in md.outputs:
        assert u.dependencies, u.variable.name
        deps = {d.name for d in u.dependencies}
        assert deps <= inputs
        assert {"x[1]", "xd[1]"} <= deps


# ---------------------------------------------------------------------- 2. reference results
def test_pendulum_matches_solve_ivp(new: Callable[..., FmuInstance]) -> None:
    angle0 = 0.05
    inst = initialized(new, "InvertedPendulum", {"angle0": angle0, "angular_velocity0": 0.0})
    u = inst.make_real_port(["force", "disturbance"], "test")
    u.write(np.zeros(2))
    y = inst.make_real_port(["angle", "angular_velocity"], "test")
    n = 500
    got = np.empty((n + 1, 2))
    got[0] = y.read()
    for k in range(n):
        inst.do_step(k * H, H)
        got[k + 1] = y.read()

    p = PendulumParams()
    t_eval = np.arange(n + 1) * H
    sol = solve_ivp(
        lambda t, x: rhs(t, x, np.zeros(2), p),
        (0.0, n * H),
        [angle0, 0.0],
        t_eval=t_eval,
        rtol=1e-10,
        atol=1e-12,
        method="DOP853",
    )
    assert sol.success
    np.testing.assert_allclose(got, sol.y.T, rtol=0, atol=1e-7)
    assert got[-1, 0] > angle0  # it falls (unstable upright), not trivially constant


def test_reference_generator_analytic(new: Callable[..., FmuInstance]) -> None:
    amp, om, ph, off = 0.2, 3.0, 0.1, 0.5
    inst = initialized(
        new,
        "ReferenceGenerator",
        {"amplitude[1]": amp, "omega[1]": om, "phase[1]": ph, "offset[1]": off},
    )
    out = inst.make_real_port(["y[1]", "dy[1]", "ddy[1]", "y[2]", "dy[2]"], "test")
    # initial outputs at t = 0
    np.testing.assert_allclose(
        out.read()[:3],
        [off + amp * math.sin(ph), amp * om * math.cos(ph), -amp * om**2 * math.sin(ph)],
        rtol=0, atol=1e-12,
    )
    h = 0.01
    for k in range(70):
        inst.do_step(k * h, h)
    t = 0.7
    arg = om * t + ph
    y, dy, ddy, y2, dy2 = out.read()
    assert y == pytest.approx(off + amp * math.sin(arg), abs=1e-12)
    assert dy == pytest.approx(amp * om * math.cos(arg), abs=1e-12)
    assert ddy == pytest.approx(-amp * om * om * math.sin(arg), abs=1e-12)
    assert (y2, dy2) == (0.0, 0.0)  # untouched channel: amplitude 0, offset 0


@pytest.mark.parametrize("name", CONTROLLERS)
def test_controller_output_identities(new: Callable[..., FmuInstance], name: str) -> None:
    inst = initialized(new, name)
    inp = inst.make_real_port(CONTROLLER_INPUTS, "test")
    out = inst.make_real_port(["u[1]", "u_ff[1]", "u_hinf[1]", "u_damp[1]", "e[1]", "s[1]"], "t")
    lam = start_values(inst.image.path)["Lam[1,1]"]
    values = [0.05, 0.1, -0.05, 0.03, -0.02]
    inp.write(values)
    xd, xd_dot, _, x, x_dot = values
    for k in range(5):
        inst.do_step(k * H, H)
        u, u_ff, u_hinf, u_damp, e, s = out.read()
        assert u == pytest.approx(u_ff + u_hinf + u_damp, abs=1e-12)
        assert e == pytest.approx(xd - x, abs=1e-12)
        assert s == pytest.approx((xd_dot - x_dot) + lam * (xd - x), abs=1e-12)
        assert u_hinf != 0.0


@pytest.mark.parametrize("name", CONTROLLERS)
def test_controller_matches_plain_controller(new: Callable[..., FmuInstance], name: str) -> None:
    inst = new(name)
    inp = inst.make_real_port(CONTROLLER_INPUTS, "test")
    names = ["u[1]", "u_ff[1]", "u_hinf[1]", "u_damp[1]", "e[1]", "s[1]"]
    out = inst.make_real_port(names, "test")
    in0 = [0.05, 0.1, -0.05, 0.03, -0.02]
    in1 = [0.051, 0.099, -0.051, 0.031, -0.019]
    inp.write(in0)
    inst.exit_initialization_mode()

    ctrl = controller_from_starts(name, start_values(inst.image.path))
    ref0 = ctrl.control(*(np.array([v]) for v in in0))
    got0 = out.read().copy()
    want0 = [ref0.u[0], ref0.u_ff[0], ref0.u_hinf[0], ref0.u_damp[0], ref0.e[0], ref0.s[0]]
    np.testing.assert_allclose(got0, want0, rtol=0, atol=1e-12)

    inp.write(in1)
    inst.do_step(0.0, H)
    ctrl.adapt(H)
    ref1 = ctrl.control(*(np.array([v]) for v in in1))
    want1 = [ref1.u[0], ref1.u_ff[0], ref1.u_hinf[0], ref1.u_damp[0], ref1.e[0], ref1.s[0]]
    np.testing.assert_allclose(out.read(), want1, rtol=0, atol=1e-12)
    norms = inst.make_real_port(["theta_f_norm", "theta_g_norm", "g_hat_min_eig"], "test")
    np.testing.assert_allclose(
        norms.read(),
        [math.sqrt(ref1.theta_norm_sq_f), math.sqrt(ref1.theta_norm_sq_g), ref1.g_hat_min_eig],
        rtol=0, atol=1e-12,
    )
    assert ref1.theta_norm_sq_f > 0  # adaptation happened over the step


# ---------------------------------------------------------------------- 3. bad inputs
@pytest.mark.parametrize("bad", [math.nan, math.inf, 1e300], ids=["nan", "inf", "1e300"])
@pytest.mark.parametrize("name", list(NUMERIC_INPUT))
def test_bad_input_discards_step(new: Callable[..., FmuInstance], name: str, bad: float) -> None:
    inst = initialized(new, name)
    var = NUMERIC_INPUT[name]
    port = inst.make_real_port([var], "test")
    out = inst.make_real_port(output_names(inst), "test")
    inst.do_step(0.0, H)
    before = out.read().copy()
    n_log = len(inst.log)
    port.write([bad])
    with pytest.raises(FMUError) as info:
        inst.do_step(H, H)
    assert info.value.status == 2  # fmi2Discard
    assert info.value.function == "fmi2DoStep"
    new_msgs = inst.log[n_log:]
    assert any(f"input {var} =" in m for m in new_msgs), new_msgs
    # state untouched, and the instance goes on once the input is valid again
    np.testing.assert_array_equal(out.read(), before)
    port.write([0.0])
    inst.do_step(H, H)
    assert np.all(np.isfinite(out.read()))


# ---------------------------------------------------------------------- 4. bad parameters
@pytest.mark.parametrize(
    ("name", "param", "value", "reason"),
    [
        ("InvertedPendulum", "m", -1.0, "must be > 0"),
        ("InvertedPendulum", "mc", -1.0, "must be > 0"),
        ("InvertedPendulum", "l", math.nan, "not finite"),
        ("InvertedPendulum", "n_substeps", 0, "must be an integer"),
        ("ReferenceGenerator", "amplitude[1]", -1.0, "must be >= 0"),
        ("FFBController", "gamma_f", -1.0, "must be >= 0"),
        ("FFBController", "psi", math.nan, "not finite"),
        ("FBController", "gamma_g", math.inf, "not finite"),
    ],
)
def test_invalid_parameter_fails_initialization(
    new: Callable[..., FmuInstance], name: str, param: str, value: float, reason: str
) -> None:
    inst = new(name, {param: value})
    with pytest.raises(FMUError) as info:
        inst.exit_initialization_mode()
    inst.init_failed = True  # type: ignore[attr-defined]
    assert info.value.function == "fmi2ExitInitializationMode"
    assert info.value.status == 3  # fmi2Error: the interpreter goes on, the instance can be freed
    msgs = [m for m in inst.log if f"parameter {param} =" in m]
    assert msgs, inst.log
    assert reason in msgs[0]
    # the runtime adds the exception: type, message, innermost frame
    exc = [m for m in inst.log if "FmuParameterError:" in m]
    assert exc and "(at slave.py:" in exc[0] and "in exit_initialization_mode)" in exc[0], inst.log


def test_free_after_failed_initialization(fmu_paths: dict[str, Path]) -> None:
    """An instance whose initialization failed (fmi2Error) is freed, the library unloaded,
    and new instances work; memory churn and garbage collection afterwards are harmless."""
    import gc

    img = load_image(fmu_paths["InvertedPendulum"])
    for i in range(10):
        inst = FmuInstance(f"failed{i}", img)
        inst.instantiate()
        inst.setup_experiment(0.0, None)
        inst.enter_initialization_mode()
        inst.set_start("m", -1.0, "test")
        with pytest.raises(FMUError) as info:
            inst.exit_initialization_mode()
        assert info.value.status == 3 and not inst.fatal
        inst.free()
        gc.collect()
        good = FmuInstance(f"good{i}", img)
        good.instantiate()
        good.setup_experiment(0.0, None)
        good.enter_initialization_mode()
        good.exit_initialization_mode()
        good.do_step(0.0, H)
        good.terminate()
        good.free()
    junk = [{"a": bytearray(100)} for _ in range(100000)]
    del junk
    gc.collect()


# ---------------------------------------------------------------------- 5. FMU state
def _run(inst: FmuInstance, k0: int, n: int, record: bool = True) -> np.ndarray:
    inp = inst.make_real_port(input_names(inst), "test") if input_names(inst) else None
    out = inst.make_real_port(output_names(inst), "test")
    rows = []
    for k in range(k0, k0 + n):
        if inp is not None:
            if inp.n == 5:
                inp.write(drive(k))
            elif inp.n == 2:
                inp.write([0.5 * math.sin(k), 0.1 * math.cos(k)])
            else:  # two-link arm (4 inputs) and its controllers (10 inputs)
                inp.write([0.05 * math.sin(0.01 * k + j) for j in range(inp.n)])
        inst.do_step(k * H, H)
        if record:
            rows.append(out.read().copy())
    return np.array(rows)


@pytest.mark.parametrize("name", FMU_NAMES)
def test_state_round_trip(new: Callable[..., FmuInstance], name: str) -> None:
    params = {"amplitude[1]": 0.3, "omega[1]": 2.0} if name == "ReferenceGenerator" else {}
    inst = initialized(new, name, params)
    _run(inst, 0, 10, record=False)
    state = inst.get_state()
    first = _run(inst, 10, 20)
    inst.set_state(state)
    second = _run(inst, 10, 20)
    assert first.shape == (20, len(output_names(inst)))
    assert np.array_equal(first, second)  # bit-identical
    assert not np.array_equal(first[0], first[-1])  # the outputs do evolve

    # through serialization
    fmu: FMU2Slave = inst._fmu
    data = fmu.serializeFMUstate(state)
    assert isinstance(data, bytes) and len(data) > 0
    _run(inst, 30, 7, record=False)  # move elsewhere first
    restored = fmu.deSerializeFMUstate(data)
    fmu.setFMUstate(restored)
    third = _run(inst, 10, 20)
    assert np.array_equal(first, third)
    inst.free_state(restored)
    inst.free_state(state)


# ---------------------------------------------------------------------- 6. two instances
def _fmpy_pendulum(unzip: Path, guid: str, instance: str, angle0_vr: int, angle0: float,
                   messages: list[bytes]) -> FMU2Slave:
    fmu = FMU2Slave(
        guid=guid, unzipDirectory=str(unzip), modelIdentifier="InvertedPendulum",
        instanceName=instance,
    )
    # own callbacks (no fmpy logger proxy): messages come unformatted but to this instance
    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(lambda c, name, status, cat, msg: messages.append(msg))
    cb.allocateMemory = defaultCallbacks.allocateMemory
    cb.freeMemory = defaultCallbacks.freeMemory
    fmu.instantiate(callbacks=cb, loggingOn=True)  # fmu.callbacks keeps cb alive
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setReal([angle0_vr], [angle0])
    fmu.exitInitializationMode()
    return fmu


def test_two_instances_are_independent(fmu_paths: dict[str, Path]) -> None:
    img = load_image(fmu_paths["InvertedPendulum"])
    vr = {v.name: v.valueReference for v in img.md.modelVariables}
    out_vr = [vr["angle"], vr["angular_velocity"]]
    n = 100
    messages: list[bytes] = []

    def alone(angle0: float) -> np.ndarray:
        fmu = _fmpy_pendulum(img.unzip_dir, img.md.guid, f"alone_{angle0}", vr["angle0"], angle0, messages)
        rows = []
        for k in range(n):
            fmu.doStep(k * H, H)
            rows.append(fmu.getReal(out_vr))
        fmu.terminate()
        fmu.fmi2FreeInstance(fmu.component)  # never freeInstance(): it unloads the library
        return np.array(rows)

    ref_a, ref_b = alone(0.01), alone(0.02)
    a = _fmpy_pendulum(img.unzip_dir, img.md.guid, "a", vr["angle0"], 0.01, messages)
    b = _fmpy_pendulum(img.unzip_dir, img.md.guid, "b", vr["angle0"], 0.02, messages)
    rows_a, rows_b = [], []
    for k in range(n):
        a.doStep(k * H, H)
        b.doStep(k * H, H)
        rows_a.append(a.getReal(out_vr))
        rows_b.append(b.getReal(out_vr))
    for f in (a, b):
        f.terminate()
        f.fmi2FreeInstance(f.component)
    assert np.array_equal(np.array(rows_a), ref_a)
    assert np.array_equal(np.array(rows_b), ref_b)
    assert not np.allclose(ref_a, ref_b)
    assert messages == []
    assert ref_a[0, 0] == pytest.approx(0.01, abs=1e-4)
    assert ref_b[0, 0] == pytest.approx(0.02, abs=1e-4)


# ---------------------------------------------------------------------- 7. bad step size
@pytest.mark.parametrize("h", [0.0, -1e-3], ids=["zero", "negative"])
@pytest.mark.parametrize("name", FMU_NAMES)
def test_non_positive_step_size(new: Callable[..., FmuInstance], name: str, h: float) -> None:
    inst = initialized(new, name)
    out = inst.make_real_port(output_names(inst), "test")
    before = out.read().copy()
    n_log = len(inst.log)
    with pytest.raises(FMUError) as info:
        inst.do_step(0.0, h)
    assert info.value.status >= 2
    assert any("invalid step" in m for m in inst.log[n_log:]), inst.log
    np.testing.assert_array_equal(out.read(), before)
    inst.do_step(0.0, H)  # still usable


# ---------------------------------------------------------------------- simulate_fmu
def test_simulate_fmu_cross_check(fmu_paths: dict[str, Path], new: Callable[..., FmuInstance]) -> None:
    """fmpy's own simulate_fmu (which unloads the library at its end) in this process,
    twice, against our instance stepped by hand."""
    from fmpy import simulate_fmu

    for _ in range(2):
        res = simulate_fmu(str(fmu_paths["InvertedPendulum"]), stop_time=0.1, step_size=1e-3,
                           output_interval=1e-3, start_values={"angle0": 0.05},
                           output=["angle", "angular_velocity"])
        sim = np.stack([res["time"], res["angle"], res["angular_velocity"]], axis=1)
        assert sim.shape == (101, 3)

    inst = initialized(new, "InvertedPendulum", {"angle0": 0.05})
    y = inst.make_real_port(["angle", "angular_velocity"], "test")
    rows = [y.read().copy()]
    for k in range(100):
        inst.do_step(k * H, H)
        rows.append(y.read().copy())
    np.testing.assert_allclose(sim[:, 0], np.arange(101) * H, rtol=0, atol=1e-12)
    np.testing.assert_allclose(sim[:, 1:], np.array(rows), rtol=0, atol=1e-12)
