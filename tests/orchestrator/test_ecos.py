"""Every packed ``.ssp`` runs in ecos (``ecospy``, a C++ co-simulation engine) with the packed
parameters, as in our Jacobi run.

ecos applies only the parameter set named at initialization (``--parameterSet NAME`` on its
command line, ``init(parameter_set=NAME)`` in Python); the archive's components share one set,
named after the system, so that one name applies every packed parameter (the designed gains
among them). Without it ecos would run the FMUs' defaults, which is checked to differ. ecos has
no place for a component's own rate in our files (they carry none in components, see
:mod:`fuzzycosim.orchestrator.ssp`), so a decimated system is compared with our Jacobi run at
every decimation 1.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from test_omsimulator import (
    TOLERANCE,
    compared_signals,
    jacobi_run,
    scaled_differences,
    steps_for,
    systems_marked,
    undecimated,
)

from fuzzycosim.app import pack_systems
from fuzzycosim.orchestrator.loader import load_system


@pytest.fixture(scope="module")
def ecos_simulation() -> type:
    """ecospy's ``EcosSimulation``, or skip (not installed, or its library cannot load)."""
    try:
        from ecospy.EcosSimulation import EcosSimulation
    except ImportError:
        pytest.skip("ecospy is not installed (pip install ecospy)")
    except OSError as exc:  # libecosc.so needs libtbb12
        pytest.skip(f"ecos's library cannot be loaded ({exc}; it needs libtbb12)")
    return EcosSimulation


@pytest.fixture(scope="module")
def ssps(fmu_dir: Path) -> dict[str, Path]:
    return {p.stem: p for p in pack_systems(fmu_dir.parent)}


def run_ecos(simulation: type, ssp: Path, step: float, steps: int, signals: list[str],
             parameter_set: str | None) -> dict[str, np.ndarray]:
    """``{signal: values after each of ``steps`` base steps}`` of ecos on the unmodified ``ssp``."""
    sim = simulation(step, ssp_path=str(ssp))
    try:
        sim.init(parameter_set=parameter_set)
        rows = []
        for _ in range(steps):
            sim.step()
            rows.append([sim.get_real(s.replace(".", "::", 1)) for s in signals])
        sim.terminate()
    finally:
        sim.free()
    data = np.array(rows)
    return {s: data[:, j] for j, s in enumerate(signals)}


@pytest.mark.slow
@pytest.mark.parametrize("name", systems_marked())
def test_ecos_runs_packed_system_as_our_jacobi(name: str, ssps: dict[str, Path], fmu_dir: Path,
                                               ecos_simulation: type) -> None:
    """ecos with the packed parameter set (named after the system) equals our Jacobi run of the
    same file to 1e-9 (relative, as in :mod:`test_omsimulator`) on every connected output at
    every base step."""
    ssp = ssps[name]
    system = load_system(ssp)
    signals = compared_signals(system)
    steps = steps_for(system)
    ecos = run_ecos(ecos_simulation, ssp, system.step_size, steps, signals, system.name)
    decimated = any(c.decimation != 1 for c in system.components.values())
    ours = jacobi_run(undecimated(system) if decimated else system, fmu_dir, steps * system.step_size, signals)
    diffs = scaled_differences(ecos, {s: ours.series(s)[1:] for s in signals})  # after each step
    worst = max(diffs, key=diffs.get)
    print(f"{name}: ecos vs Jacobi max scaled |diff| {diffs[worst]:.3g} ({worst}, {steps} steps)")
    assert all(math.isfinite(d) for d in diffs.values())
    assert diffs[worst] <= TOLERANCE, f"{name}: {worst} differs from ecos by {diffs[worst]:g}"


def test_ecos_applies_the_packed_parameters_by_the_system_name(ssps: dict[str, Path],
                                                               ecos_simulation: type) -> None:
    """The designed gain is the packed one with the set named after the system, the FMU's
    default without a set: the name is what makes ecos apply the file's parameters."""
    ssp = ssps["pendulum-ffb"]
    system = load_system(ssp)
    packed = system.components["controller"].parameters["K[1,1]"]
    runs = {pset: run_ecos(ecos_simulation, ssp, system.step_size, 1, ["controller.K[1,1]"], pset)
            for pset in (system.name, None)}
    assert runs[system.name]["controller.K[1,1]"][0] == packed
    assert runs[None]["controller.K[1,1]"][0] != packed
