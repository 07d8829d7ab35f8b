"""A system bound to its FMUs: loaded and checked once, then taken by every consumer.

:func:`bind` resolves each component's FMU (from the folder of the file that names it, or
the project's build folder for a name), reads each distinct FMU once, and checks every
connection against the model descriptions (the endpoints exist, an output feeds an
input, the types match). The :class:`BoundSystem` it returns is what execution, the
schedule (``plan``), the SSP writer and the system-as-FMU export take, so that each of
them sees the same files and the same checks.
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass
from pathlib import Path

from .algorithm import FixedStepAlgorithm, Schedule
from .errors import SystemStructureError
from .fmu import FmuImage, load_image
from .structure import SystemStructure, did_you_mean

__all__ = ["BoundSystem", "bind"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class BoundSystem:
    """A checked system and its loaded FMUs.

    Attributes
    ----------
    system : SystemStructure
        The system (with its study).
    fmu_dir : Path
        Where FMUs named by name were looked up.
    images : dict
        The loaded FMU of each component (components of one FMU share one image).
    """

    system: SystemStructure
    fmu_dir: Path
    images: dict[str, FmuImage]

    @property
    def fmu_paths(self) -> dict[str, Path]:
        """The FMU file of each component."""
        return {name: img.path for name, img in self.images.items()}

    def unconnected_inputs(self) -> dict[str, tuple[str, str]]:
        """Inputs no connection drives: ``{"instance.variable": (start value, where it comes from)}``.

        Such an input holds its start value for the whole run: the value the system file gives
        it (``parameters:``) or else the FMU's own start value.
        """
        driven = {c.target for c in self.system.connections}
        out: dict[str, tuple[str, str]] = {}
        for name, img in self.images.items():
            given = self.system.components[name].parameters
            for vname, v in img.variables.items():
                ref = f"{name}.{vname}"
                if v.causality != "input" or ref in driven:
                    continue
                if vname in given:
                    out[ref] = (str(given[vname]), "system file")
                else:
                    out[ref] = (str(v.start) if v.start is not None else "none", "FMU default")
        return out

    @property
    def unique_images(self) -> list[FmuImage]:
        """Each distinct FMU once."""
        seen: dict[int, FmuImage] = {}
        for img in self.images.values():
            seen.setdefault(id(img), img)
        return list(seen.values())

    def schedule(self, algorithm: str | None = None, *, break_loops: bool = False) -> Schedule:
        """The fixed-step schedule of the system (default: its study's algorithm)."""
        return FixedStepAlgorithm(algorithm or self.system.study.algorithm,
                                  break_loops=break_loops).schedule(self.system, self.images)


def bind(system: SystemStructure | BoundSystem, fmu_dir: Path) -> BoundSystem:
    """Load every FMU of ``system`` once and check its connections; a bound system is returned as is.

    Raises
    ------
    SystemStructureError
        Missing FMUs (all named in one message) or an unreadable FMU; an FMU that can be
        instantiated only once per process but is used by several components; a connection
        whose ends do not exist, do not go from an output to an input, or differ in type
        (a String connects only to a String), or connect Binary or Clock variables (not exchanged).
    """
    if isinstance(system, BoundSystem):
        return system
    paths = {name: system.resolve_fmu(comp.fmu, fmu_dir) for name, comp in system.components.items()}
    missing = {name: path for name, path in paths.items() if not path.exists()}
    if missing:  # every one named at once
        unbuilt = [n for n in missing if Path(system.components[n].fmu).suffix != ".fmu"]
        built = sorted(q.stem for q in Path(fmu_dir).glob("*.fmu")) if Path(fmu_dir).is_dir() else []
        if unbuilt and built and len(unbuilt) == len(missing):  # FMUs are built there, not one of this name
            names = "; ".join(f"unknown FMU {str(system.components[n].fmu)!r} (component {n})"
                              f"{did_you_mean(str(system.components[n].fmu), built)}" for n in unbuilt)
            raise SystemStructureError(f"system {system.name}: {names}; FMUs of that name are looked up in "
                                       f"{fmu_dir}: {', '.join(built)}")
        hint = f"; not built in {fmu_dir} (run 'fuzzycosim build')" if unbuilt else ""
        if len(missing) == 1:
            ((name, path),) = missing.items()
            raise SystemStructureError(f"system {system.name}: FMU {path} does not exist (component {name}){hint}")
        raise SystemStructureError(f"system {system.name}: {len(missing)} FMUs do not exist: "
                                   + ", ".join(f"{path} (component {n})" for n, path in missing.items()) + hint)
    cache: dict[Path, FmuImage] = {}
    images: dict[str, FmuImage] = {}
    for name, path in paths.items():
        if path not in cache:
            cache[path] = load_image(path)
        images[name] = cache[path]
    users: dict[int, list[str]] = {}
    for name, img in images.items():
        users.setdefault(id(img), []).append(name)
    for names in users.values():
        cs = images[names[0]].md.coSimulation
        if getattr(cs, "needsExecutionTool", False):
            # reported, not refused: whether the tool is there cannot be checked from outside (this
            # project's FMUs declare it because they need a Python 3 installation)
            logger.info("%s: %s declares needsExecutionTool", names[0], images[names[0]].md.modelName)
        if len(names) > 1 and getattr(cs, "canBeInstantiatedOnlyOncePerProcess", False):
            raise SystemStructureError(
                f"system {system.name}: components {', '.join(names)} share {images[names[0]].md.modelName}, which "
                "can be instantiated only once per process (canBeInstantiatedOnlyOncePerProcess)")
    system = _expand_arrays(system, images)
    for c in system.connections:
        where = f"system {system.name}: connection {c.source} -> {c.target}"
        sv = images[c.source_instance].variable(c.source_variable, where)
        tv = images[c.target_instance].variable(c.target_variable, where)
        if sv.causality != "output":
            raise SystemStructureError(f"{where}: {c.source} is not an output")
        if tv.causality != "input":
            raise SystemStructureError(f"{where}: {c.target} is not an input")
        if sv.type in ("Binary", "Clock") or tv.type in ("Binary", "Clock"):
            raise SystemStructureError(f"{where}: {sv.type} variables are not exchanged (connections of Binary "
                                       "and Clock variables are not supported)")
        widening = sv.type in ("Integer", "Enumeration") and tv.type == "Real"  # exact: any 32-bit integer
        if sv.type != tv.type and not widening:
            raise SystemStructureError(f"{where}: {sv.type} output to {tv.type} input (connected variables must "
                                       "have the same type, or go from Integer or Enumeration to Real)")
        if c.explicit and tv.type != "Real":
            raise SystemStructureError(f"{where}: a linear transformation applies to connections into Real inputs only")
    return BoundSystem(system, Path(fmu_dir), images)


def _array_elements(image: FmuImage, name: str) -> list[str]:
    """The element names of an FMI 3.0 array variable ``name`` (``y`` -> ``y[1]``, ``y[2]``), or []."""
    if not image.fmi3 or name in image.variables:
        return []
    return [n for n, e in image.variables.items() if e.variable.name == name and n != name]


def _expand_arrays(system: SystemStructure, images: dict[str, FmuImage]) -> SystemStructure:
    """``system`` with each connection between two whole FMI 3.0 arrays (``a.y -> b.u``) made
    element by element (same shape required); the system itself if there is none."""
    out, changed = [], False
    for c in system.connections:
        src = _array_elements(images[c.source_instance], c.source_variable)
        dst = _array_elements(images[c.target_instance], c.target_variable)
        if not (src and dst):
            out.append(c)
            continue
        shape = [n[len(c.source_variable):] for n in src]
        if shape != [n[len(c.target_variable):] for n in dst]:
            raise SystemStructureError(f"system {system.name}: connection {c.source} -> {c.target}: the arrays "
                                       f"have different shapes ({len(src)} and {len(dst)} elements)")
        changed = True
        out.extend(dataclasses.replace(c, source=f"{c.source_instance}.{a}", target=f"{c.target_instance}.{b}")
                   for a, b in zip(src, dst, strict=True))
    if not changed:
        return system
    expanded = dataclasses.replace(system, connections=out)
    expanded.validate()
    return expanded
