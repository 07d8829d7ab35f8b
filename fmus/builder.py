"""Build every FMU source under ``fmus/`` into a compliant FMI 2.0 or FMI 3.0 co-simulation FMU.

The slave classes use pythonfmu's Python API (``Fmi2Slave``, variable declarations);
the binary is the project's own C runtime (:mod:`fmus.runtime`), compiled per FMU with
the system C compiler (``runtime="pythonfmu"`` ships pythonfmu 0.7's prebuilt wrapper
instead). This module assembles the archive itself so that the model description is
complete and valid, which pythonfmu's own builder does not achieve (fmpy's validator
rejects its output: no InitialUnknowns, no units, no dependencies).

Layout of a built FMU::

    modelDescription.xml              written from the slave's variable metadata
    binaries/linux64/<Name>.so        the runtime, SONAME <Name>.so
    binaries/win64/<Name>.dll         the runtime cross-compiled with MinGW-w64 when it is
                                      installed, else none (one warning per build)
    resources/runtime.cfg             GUID, entry module, the build interpreter (libpython,
                                      home, module search path) for non-Python hosts
    resources/fuzzycosim_runtime.py   Python half of the runtime (fmus/runtime/bootstrap.py)
    resources/slavemodule.txt         name of the entry module (pythonfmu's wrapper reads it)
    resources/<pkg>_entry.py          generated entry module (see ENTRY_TEMPLATE)
    resources/<pkg>/controllers/      the project's own code, vendored
    resources/<pkg>/fmus/...          the FMU's folder and fmus/common
    resources/<pkg>/pythonfmu/        pythonfmu's Python API
    resources/requirements.txt        the third-party packages the FMU's code imports
    resources/build-hash.txt          content hash of everything above
    documentation/index.html          the FMU's readme

``<pkg>`` is ``fcs_<folder>_<hash8>``: unique per FMU and per source version, the same in
every checkout and interpreter (:func:`code_digest`, contents only). The vendored
code is a real package of that name: its absolute imports of the project's packages
(``from controllers.fuzzy import ...``) are rewritten to ``from <pkg>.controllers.fuzzy
import ...`` when it is written into the archive (line numbers unchanged), so two FMUs
(or two versions of one) in one process never share or replace each other's modules,
and imports made late (inside functions) resolve like the others.

An FMI 3.0 FMU (``fmi_version="3.0"``, written from the same slave class) has the same
layout with the FMI 3.0 model description (:func:`model_description_xml3`: arrays for the
declared vectors and matrices, ``instantiationToken``) and binaries compiled from the
runtime's FMI 3.0 layer in ``binaries/x86_64-linux/`` and ``binaries/x86_64-windows/``
(the latter only with MinGW-w64; pythonfmu has no FMI 3.0 wrapper). ``build_all`` puts the
FMI 3.0 FMUs in the ``3.0/`` folder of the FMI 2.0 ones by convention
(:data:`FMI3_SUBDIR`).

A build is skipped when the content hash of an FMU's inputs is unchanged.
"""

from __future__ import annotations

import ast
import hashlib
import html
import importlib
import importlib.metadata
import inspect
import io
import json
import logging
import os
import re
import sys
import time
import uuid
import zipfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree as ET

import pythonfmu

from fuzzycosim.fmus import runtime as fcs_runtime
from fuzzycosim.fmus.common.slave import FMI3_TYPES, Fmi3Variable, FuzzySlave

__all__ = [
    "BuildError",
    "BuildResult",
    "FmuSource",
    "RUNTIMES",
    "build_all",
    "build_fmu",
    "discover_sources",
    "FMI3_SUBDIR",
    "FMI_VERSIONS",
    "model_description_xml",
    "model_description_xml3",
    "requirements",
    "unit_definitions",
]

logger = logging.getLogger(__name__)
#: what a command is doing, for the person waiting (the CLI shows it unless --no-progress)
progress = logging.getLogger("fuzzycosim.progress")


def _built_digest(target: Path) -> str | None:
    """The source digest recorded in a built FMU (None: absent or unreadable)."""
    try:
        with zipfile.ZipFile(target) as zf:
            return zf.read("resources/build-hash.txt").decode().strip()
    except (OSError, KeyError, zipfile.BadZipFile):
        return None

FMUS_DIR = Path(__file__).resolve().parent
ROOT = FMUS_DIR.parent
BUILDER_VERSION = "4"
#: the FMU binaries: the project's own C runtime, or pythonfmu 0.7's prebuilt wrapper
RUNTIMES = ("fuzzycosim", "pythonfmu")
#: the FMI versions the builder writes
FMI_VERSIONS = ("2.0", "3.0")
#: folder of the FMI 3.0 FMUs inside the FMI 2.0 FMU folder (``build/fmus/3.0``)
FMI3_SUBDIR = "3.0"
#: FMI 3.0 platform tuple of each FMI 2.0 platform folder the runtime compiles for
FMI3_PLATFORMS = {"linux64": "x86_64-linux", "win64": "x86_64-windows"}
#: top-level packages of the project that FMUs vendor (their imports are rewritten)
OWN_PACKAGES = ("controllers", "fmus", "orchestrator", "pythonfmu")


class BuildError(RuntimeError):
    """An FMU source cannot be built (missing class, invalid metadata, ...)."""


@dataclass(frozen=True)
class FmuSource:
    """One FMU source folder (``fmus/<folder>/`` or a generated one) and its slave class.

    The class may declare ``EXTRA_PACKAGES`` (top-level project packages to vendor
    besides ``controllers`` and ``fmus``, e.g. ``orchestrator`` for an exported loop)
    and ``RESOURCE_FILES`` (``{archive name: path}`` copied into ``resources/``).
    """

    folder: str
    cls: type[FuzzySlave]
    source_dir: Path | None = None

    @property
    def name(self) -> str:
        return self.cls.fmu_name

    @property
    def path(self) -> Path:
        return self.source_dir if self.source_dir is not None else FMUS_DIR / self.folder

    @property
    def extra_packages(self) -> tuple[str, ...]:
        return tuple(getattr(self.cls, "EXTRA_PACKAGES", ()))

    @property
    def resource_files(self) -> dict[str, Path]:
        return {k: Path(v) for k, v in getattr(self.cls, "RESOURCE_FILES", {}).items()}


@dataclass(frozen=True)
class BuildResult:
    """What ``build_fmu`` did."""

    name: str
    path: Path
    rebuilt: bool
    digest: str


# ---------------------------------------------------------------------- units
_BASE = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
_DERIVED = {
    "N": {"kg": 1, "m": 1, "s": -2},
    "J": {"kg": 1, "m": 2, "s": -2},
    "W": {"kg": 1, "m": 2, "s": -3},
    "Hz": {"s": -1},
    "1": {},
}
_TOKEN = re.compile(r"^([A-Za-z]+|1)(-?\d+)?$")


def _unit_exponents(unit: str) -> dict[str, int]:
    """Exponents of the SI base units (plus rad) of a unit string like ``N.s/rad`` or ``m/s2``."""
    num, _, den = unit.partition("/")
    exps: dict[str, int] = {}
    for part, sign in ((num, 1), (den, -1)):
        if not part:
            continue
        for tok in part.split("."):
            mt = _TOKEN.match(tok)
            if not mt:
                raise BuildError(f"unit {unit!r}: cannot parse {tok!r}")
            sym, power = mt.group(1), int(mt.group(2) or 1)
            if sym in _BASE:
                base = {sym: 1}
            elif sym in _DERIVED:
                base = _DERIVED[sym]
            else:
                raise BuildError(f"unit {unit!r}: unknown symbol {sym!r}")
            for k, v in base.items():
                exps[k] = exps.get(k, 0) + sign * power * v
    return {k: v for k, v in exps.items() if v != 0}


def unit_definitions(units: set[str]) -> ET.Element:
    """``UnitDefinitions`` element for the given unit names (FMI 2.0 §2.2.2)."""
    root = ET.Element("UnitDefinitions")
    for u in sorted(units):
        el = ET.SubElement(root, "Unit", name=u)
        exps = _unit_exponents(u)
        ET.SubElement(el, "BaseUnit", {k: str(v) for k, v in sorted(exps.items())})
    return root


# ---------------------------------------------------------------------- discovery
def discover_sources() -> list[FmuSource]:
    """Every ``fmus/<folder>/model.py`` with exactly one ``FuzzySlave`` subclass."""
    sources = []
    for model in sorted(FMUS_DIR.glob("*/model.py")):
        folder = model.parent.name
        if folder == "common":
            continue
        modname = f"fuzzycosim.fmus.{folder}.model"
        try:
            module = importlib.import_module(modname)
        except Exception as exc:  # noqa: BLE001 - report any import failure of user code
            raise BuildError(f"fmus/{folder}/model.py cannot be imported: {exc}") from exc
        classes = [
            obj
            for _, obj in inspect.getmembers(module, inspect.isclass)
            if issubclass(obj, FuzzySlave) and obj.__module__ == modname
        ]
        if len(classes) != 1:
            raise BuildError(
                f"fmus/{folder}/model.py must define exactly one FuzzySlave subclass, "
                f"found {len(classes)}"
            )
        sources.append(FmuSource(folder, classes[0]))
    names = [s.name for s in sources]
    dupes = {n for n in names if names.count(n) > 1}
    if dupes:
        raise BuildError(f"duplicate FMU names: {sorted(dupes)}")
    return sources


def _code_files(src: FmuSource) -> list[tuple[Path, str]]:
    """(file, archive path under the vendored package) of everything the FMU needs."""
    files: list[tuple[Path, str]] = []
    bases = [(ROOT / "controllers", "controllers"), (FMUS_DIR / "common", "fmus/common"),
             (src.path, f"fmus/{src.folder}")]
    bases += [(ROOT / pkg, pkg) for pkg in src.extra_packages]
    for base, rel in bases:
        for f in sorted(base.rglob("*")):
            if f.is_file() and "__pycache__" not in f.parts and f.suffix in {".py", ".md", ".json"}:
                files.append((f, f"{rel}/{f.relative_to(base).as_posix()}"))
    files.append((FMUS_DIR / "__init__.py", "fmus/__init__.py"))
    api = Path(pythonfmu.__file__).resolve().parent
    files += [(f, f"pythonfmu/{f.name}") for f in sorted(api.glob("*.py"))]
    return files


_OWN_IMPORT = re.compile(
    r"^(?P<indent>[ \t]*)from[ \t]+(?:fuzzycosim\.)?(?P<mod>(?:" + "|".join(OWN_PACKAGES)
    + r")(?:\.[\w.]+)?)[ \t]+import\b",
    re.MULTILINE,
)
_OWN_PLAIN_IMPORT = re.compile(r"^[ \t]*import[ \t]+(?:fuzzycosim\b|(?:" + "|".join(OWN_PACKAGES) + r")\b)",
                               re.MULTILINE)
#: the application layer (fuzzycosim.app, .cli, .sweep) is never vendored
_APP_IMPORT = re.compile(r"^[ \t]*from[ \t]+fuzzycosim(?:\.(?!(?:controllers|fmus|orchestrator)\b)\w+)?[ \t]+import\b",
                         re.MULTILINE)


def vendor_source(text: str, pkg: str, where: str) -> str:
    """Rewrite absolute imports of the project's packages to the vendored package ``pkg``.

    ``from fuzzycosim.controllers.fuzzy import x`` becomes ``from <pkg>.controllers.fuzzy
    import x`` (at any indentation, so imports inside functions are covered; the bare
    ``controllers.fuzzy`` form too); line numbers are unchanged. ``import
    fuzzycosim.controllers`` (which would bind a top-level name) and imports of the
    application layer (``fuzzycosim.app``, which is not vendored) are refused.

    Raises
    ------
    BuildError
        If the source uses ``import <own package>`` or imports the application layer.
    """
    for pattern, why in ((_OWN_PLAIN_IMPORT, "use 'from <package> import ...' for the project's own packages "
                                            "(plain 'import' cannot be vendored)"),
                         (_APP_IMPORT, "FMU code cannot import the application layer (fuzzycosim.app, "
                                       "fuzzycosim.cli, ...): it is not vendored")):
        found = pattern.search(text)
        if found:
            line = text.count("\n", 0, found.start()) + 1
            raise BuildError(f"{where}:{line}: {why}")
    return _OWN_IMPORT.sub(lambda m: f"{m['indent']}from {pkg}.{m['mod']} import", text)


def _module_of(arc: str) -> str:
    return arc[:-3].replace("/", ".").removesuffix(".__init__")


def _imports(tree: ast.Module, module: str, is_package: bool) -> tuple[set[str], set[str]]:
    """(module-level, function-level) absolute module names imported by a parsed module."""
    eager: set[str] = set()
    lazy: set[str] = set()

    def visit(node: ast.AST, depth: int) -> None:
        for child in ast.iter_child_nodes(node):
            inner = depth + isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
            names: list[str] = []
            if isinstance(child, ast.Import):
                names = [a.name for a in child.names]
            elif isinstance(child, ast.ImportFrom):
                if child.level:
                    base = module.split(".") if is_package else module.split(".")[:-1]
                    base = base[: len(base) - (child.level - 1)]
                    prefix = ".".join(base + ([child.module] if child.module else []))
                    names = [prefix] + [f"{prefix}.{a.name}" for a in child.names]
                else:
                    names = [child.module or ""] + [f"{child.module}.{a.name}" for a in child.names]
            if isinstance(child, ast.If) and "TYPE_CHECKING" in ast.unparse(child.test):
                continue
            names = [n.removeprefix("fuzzycosim.") for n in names]
            (lazy if inner else eager).update(n for n in names if n)
            visit(child, inner)

    visit(tree, 0)
    return eager, lazy


def requirements(src: FmuSource) -> list[str]:
    """The third-party distributions the FMU's code imports, for ``resources/requirements.txt``.

    Follows the project modules reachable from ``fmus/<folder>/model.py`` (imports at
    module level and inside functions) and collects the third-party packages they
    import at module level; packages imported only on demand inside a function are
    listed when the slave class declares them in ``EXTRA_REQUIREMENTS`` (e.g. filterpy
    for the car EKF's optional filterpy path), so that designing-only imports (cvxpy in
    the LMI module) do not become requirements of every FMU.
    """
    trees = {}
    for f, arc in _code_files(src):
        if f.suffix == ".py" and not arc.startswith("pythonfmu/"):
            trees[_module_of(arc)] = (ast.parse(f.read_bytes(), str(f)), arc.endswith("__init__.py"))
    third: set[str] = set()
    seen: set[str] = set()
    todo = [f"fmus.{src.folder}.model"]
    while todo:
        mod = todo.pop()
        if mod in seen or mod not in trees:
            continue
        seen.add(mod)
        parts = mod.split(".")
        todo += [".".join(parts[:i]) for i in range(1, len(parts))]  # parent packages run first
        eager, lazy = _imports(trees[mod][0], mod, trees[mod][1])
        for name in eager | lazy:
            top = name.split(".")[0]
            if top in OWN_PACKAGES:
                todo.append(name)
            elif name in eager and top not in sys.stdlib_module_names and top != "__future__":
                third.add(top)
    dists = importlib.metadata.packages_distributions()
    names = {dists.get(t, [t])[0] for t in third}
    names |= set(getattr(src.cls, "EXTRA_REQUIREMENTS", ()))
    return sorted(names, key=str.lower)


def _interpreter() -> dict[str, str]:
    """The build interpreter as recorded in ``resources/runtime.cfg``."""
    return fcs_runtime.interpreter_config()


def _win64_runtime_available() -> bool:
    return fcs_runtime.find_compiler("win64") is not None


#: whether the missing MinGW-w64 compiler was reported (once per ``build_all``)
_NO_WIN64 = {"warned": False}


def _warn_no_win64() -> None:
    """Say once that the FMUs get no Windows binary: without MinGW-w64 the project's runtime
    cannot be compiled for win64, and pythonfmu's wrapper DLL would be a different runtime
    than the one ``generationTool`` names (masters choose their quirks by it)."""
    if not _NO_WIN64["warned"]:
        _NO_WIN64["warned"] = True
        logger.warning("no MinGW-w64 compiler (%s): the FMUs are built without a Windows binary; "
                       "install it (Debian: apt-get install gcc-mingw-w64-x86-64) to add one",
                       ", ".join(fcs_runtime.PLATFORMS["win64"][0]))


def code_digest(src: FmuSource, runtime: str = "fuzzycosim") -> str:
    """Content hash of the code the FMU carries: its sources, the builder and the runtime.

    It names the vendored package (``fcs_<folder>_<hash8>``) and so the modules of every
    compiled kernel the FMU holds, which are part of the kernels' cache keys. It depends on
    file contents only, never on where the project or its interpreter live: two checkouts
    of one source version vendor the same package, whose kernels one compilation serves.
    The FMI 2.0 and FMI 3.0 builds of a component vendor the same code, so they share it too.
    """
    h = hashlib.sha256()
    h.update(f"builder {BUILDER_VERSION} pythonfmu {pythonfmu.__version__} runtime {runtime}\n".encode())
    h.update(Path(__file__).read_bytes())
    if runtime == "fuzzycosim":
        h.update(fcs_runtime.source_digest().encode())
        h.update(b"win64 runtime" if _win64_runtime_available() else b"win64 none")
    for f, arc in _code_files(src):
        h.update(arc.encode() + b"\0" + f.read_bytes() + b"\0")
    for arc, f in sorted(src.resource_files.items()):
        h.update(arc.encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()


def source_digest(src: FmuSource, runtime: str = "fuzzycosim", fmi_version: str = "2.0") -> str:
    """Content hash of everything a build writes: :func:`code_digest`, the FMI version and
    the build interpreter.

    The interpreter (``resources/runtime.cfg``: libpython, home, module search path, e.g. a
    checkout's own virtual environment) decides when an FMU is rebuilt and its GUID, but not
    the name of its vendored package.
    """
    h = hashlib.sha256(code_digest(src, runtime).encode())
    if fmi_version != "2.0":
        h.update(f"fmi {fmi_version}\n".encode())
    if runtime == "fuzzycosim":
        h.update(json.dumps(_interpreter(), sort_keys=True).encode())
    return h.hexdigest()


# ---------------------------------------------------------------------- model description
def _categories_and_experiment(root: ET.Element, src: FmuSource, slave: FuzzySlave, api: str) -> None:
    """``LogCategories`` (descriptions naming the ``api``'s functions, ``fmi2`` or ``fmi3``)
    and ``DefaultExperiment``, the same in both FMI versions' model descriptions."""
    cats = ET.SubElement(root, "LogCategories")
    for name, desc in slave.log_categories.items():
        ET.SubElement(cats, "Category", name=name, description=desc.replace("fmi2", api))
    ET.SubElement(
        root,
        "DefaultExperiment",
        startTime="0.0",
        stopTime=repr(float(src.cls.default_stop)),
        stepSize=repr(float(src.cls.default_step)),
    )


def _indent(el: ET.Element) -> None:
    ET.indent(el, space="  ")


def generation_tool(runtime: str) -> str:
    """The ``generationTool`` attribute: builder version and the runtime of the binaries.

    Masters tell the project's own runtime from pythonfmu's wrapper by it (see
    ``orchestrator.quirks``).
    """
    if runtime == "pythonfmu":
        return f"fuzzycosim builder {BUILDER_VERSION} (pythonfmu {pythonfmu.__version__} wrapper)"
    return f"fuzzycosim builder {BUILDER_VERSION} (fuzzycosim FMI runtime {fcs_runtime.RUNTIME_VERSION})"


def guid_of(src: FmuSource, digest: str) -> str:
    """The FMU's GUID: derived from its name and content hash (reproducible builds)."""
    return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, f"fuzzycosim:{src.name}:{digest}")) + "}"


def model_description_xml(src: FmuSource, digest: str, runtime: str = "fuzzycosim") -> bytes:
    """The complete ``modelDescription.xml`` of an FMU source.

    Every variable gets causality, variability and (except inputs, where FMI 2.0
    forbids the attribute) initial; every Real a unit defined in UnitDefinitions;
    ``ModelStructure`` lists Outputs with their direct-feedthrough dependencies and
    InitialUnknowns (all outputs, ``initial="calculated"``).
    """
    slave = src.cls(instance_name="builder", resources=str(src.path))
    meta = slave.meta
    root = ET.Element(
        "fmiModelDescription",
        {
            "fmiVersion": "2.0",
            "modelName": src.name,
            "guid": guid_of(src, digest),
            "description": src.cls.fmu_description,
            "version": src.cls.fmu_version,
            "generationTool": generation_tool(runtime),
            "variableNamingConvention": "structured",
            "numberOfEventIndicators": "0",
        },
    )
    ET.SubElement(
        root,
        "CoSimulation",
        {
            "modelIdentifier": src.name,
            # the binary runs the model in a CPython interpreter with the packages of
            # resources/requirements.txt, installed outside the FMU
            "needsExecutionTool": "true",
            "canHandleVariableCommunicationStepSize": "true",
            "canInterpolateInputs": "false",
            "canBeInstantiatedOnlyOncePerProcess": "false",
            "canNotUseMemoryManagementFunctions": "true",
            "canGetAndSetFMUstate": "true" if getattr(src.cls, "CAN_SAVE_STATE", True) else "false",
            "canSerializeFMUstate": "true" if getattr(src.cls, "CAN_SERIALIZE_STATE",
                                                      getattr(src.cls, "CAN_SAVE_STATE", True)) else "false",
            "providesDirectionalDerivative": "false",
        },
    )
    units = {m.unit for m in meta if m.kind == "Real" and m.unit}
    missing = [m.name for m in meta if m.kind == "Real" and m.unit is None]
    if missing:
        raise BuildError(f"{src.name}: Real variables without a unit: {missing}")
    root.append(unit_definitions(units))
    _categories_and_experiment(root, src, slave, "fmi2")
    mv = ET.SubElement(root, "ModelVariables")
    index = {}
    for i, m in enumerate(meta):
        if not m.description:
            raise BuildError(f"{src.name}: variable {m.name} has no description")
        index[m.name] = i + 1
        attrs = {
            "name": m.name,
            "valueReference": str(m.vr),
            "description": m.description,
            "causality": m.causality,
            "variability": m.variability,
        }
        if m.initial is not None:
            attrs["initial"] = m.initial
        sv = ET.SubElement(mv, "ScalarVariable", attrs)
        tattrs: dict[str, str] = {}
        if m.kind == "Real" and m.unit:  # NO_UNIT: no unit attribute
            tattrs["unit"] = str(m.unit)
        if m.start is not None:
            tattrs["start"] = repr(float(m.start)) if m.kind == "Real" else str(int(m.start))
        ET.SubElement(sv, m.kind, tattrs)
    ms = ET.SubElement(root, "ModelStructure")
    outs = [m for m in meta if m.causality == "output"]

    def deps(names: tuple[str, ...], what: str, owner: str) -> str:
        try:
            return " ".join(str(index[n]) for n in names)
        except KeyError as exc:
            raise BuildError(f"{src.name}: {what} of {owner} names unknown variable {exc}") from exc

    if outs:
        o = ET.SubElement(ms, "Outputs")
        for m in outs:
            ET.SubElement(o, "Unknown", index=str(index[m.name]),
                          dependencies=deps(m.depends_on, "dependencies", m.name))
        iu = ET.SubElement(ms, "InitialUnknowns")
        for m in outs:
            ET.SubElement(iu, "Unknown", index=str(index[m.name]),
                          dependencies=deps(m.init_depends_on, "initial dependencies", m.name))
    _indent(root)
    buf = io.BytesIO()
    ET.ElementTree(root).write(buf, encoding="UTF-8", xml_declaration=True)
    return buf.getvalue()


def _fmi3_number(value: float) -> str:
    return repr(float(value))


def model_description_xml3(src: FmuSource, digest: str) -> bytes:
    """The complete FMI 3.0 ``modelDescription.xml`` of an FMU source.

    The same slave class as the FMI 2.0 description: every declared vector or matrix
    is one array variable with its ``Dimension`` elements (value reference of its first
    entry, start values in row-major order), scalars keep their FMI 2.0 value reference;
    Real variables are ``Float64``, Integer ones ``Int32``. ``time`` is the independent
    variable, with the value reference after the last of the slave's. ``ModelStructure``
    has one ``Output`` per output with its direct-feedthrough dependencies and one
    ``InitialUnknown`` per output (all ``initial="calculated"``), dependencies naming
    whole arrays.

    Parameters
    ----------
    src : FmuSource
        The FMU source (the same as for FMI 2.0).
    digest : str
        Content hash of the build; the instantiation token is derived from it.

    Returns
    -------
    bytes
        The UTF-8 XML document.

    Raises
    ------
    BuildError
        A Real variable without unit, a variable without description, a kind without an
        FMI 3.0 type, a dependency on an unknown variable.
    """
    slave = src.cls(instance_name="builder", resources=str(src.path))
    meta = slave.meta
    variables = slave.fmi3_variables()
    can_save = getattr(src.cls, "CAN_SAVE_STATE", True)
    can_serialize = getattr(src.cls, "CAN_SERIALIZE_STATE", can_save)
    root = ET.Element(
        "fmiModelDescription",
        {
            "fmiVersion": "3.0",
            "modelName": src.name,
            "instantiationToken": guid_of(src, digest),
            "description": src.cls.fmu_description,
            "version": src.cls.fmu_version,
            "generationTool": generation_tool("fuzzycosim"),
            "variableNamingConvention": "structured",
        },
    )
    ET.SubElement(
        root,
        "CoSimulation",
        {
            "modelIdentifier": src.name,
            # the binary runs the model in a CPython interpreter with the packages of
            # resources/requirements.txt, installed outside the FMU
            "needsExecutionTool": "true",
            "canBeInstantiatedOnlyOncePerProcess": "false",
            "canGetAndSetFMUState": "true" if can_save else "false",
            "canSerializeFMUState": "true" if can_serialize else "false",
            "providesDirectionalDerivatives": "false",
            "providesAdjointDerivatives": "false",
            "providesPerElementDependencies": "false",
            "canHandleVariableCommunicationStepSize": "true",
            "maxOutputDerivativeOrder": "0",
            "providesIntermediateUpdate": "false",
            "mightReturnEarlyFromDoStep": "false",
            "canReturnEarlyAfterIntermediateUpdate": "false",
            "hasEventMode": "false",
            "providesEvaluateDiscreteStates": "false",
        },
    )
    missing = [m.name for m in meta if m.kind == "Real" and m.unit is None]
    if missing:
        raise BuildError(f"{src.name}: Real variables without a unit: {missing}")
    unknown = sorted({m.kind for m in meta} - set(FMI3_TYPES))
    if unknown:
        raise BuildError(f"{src.name}: variable kinds without an FMI 3.0 type: {unknown}")
    units = {m.unit for m in meta if m.kind == "Real" and m.unit} | {"s"}
    root.append(unit_definitions(units))
    _categories_and_experiment(root, src, slave, "fmi3")
    mv = ET.SubElement(root, "ModelVariables")
    time_vr = len(meta)
    ET.SubElement(mv, "Float64", name="time", valueReference=str(time_vr), description="Simulation time",
                  causality="independent", variability="continuous", unit="s")
    owner: dict[str, Fmi3Variable] = {}
    names = {"time"}
    for v in variables:
        first = v.entries[0]
        if v.name in names:
            raise BuildError(f"{src.name}: FMI 3.0 variable name {v.name} is not unique")
        names.add(v.name)
        for m in v.entries:
            if not m.description:
                raise BuildError(f"{src.name}: variable {m.name} has no description")
            owner[m.name] = v
        attrs = {
            "name": v.name,
            "valueReference": str(v.vr),
            "description": first.description,
            "causality": first.causality,
            "variability": first.variability,
        }
        if first.initial is not None:
            attrs["initial"] = first.initial
        if first.kind == "Real" and first.unit:  # NO_UNIT: no unit attribute
            attrs["unit"] = str(first.unit)
        if first.start is not None and first.kind != "String":  # String start values are elements
            fmt = {"Real": _fmi3_number, "Boolean": lambda x: "true" if x else "false"}.get(first.kind,
                                                                                           lambda x: str(int(x)))
            attrs["start"] = " ".join(fmt(m.start) for m in v.entries)
        el = ET.SubElement(mv, v.type, attrs)
        if first.kind == "String" and first.start is not None:
            for m in v.entries:
                ET.SubElement(el, "Start", value=str(m.start))
        for n in v.shape:
            ET.SubElement(el, "Dimension", start=str(n))
    ms = ET.SubElement(root, "ModelStructure")

    def deps(dep_names: tuple[str, ...], what: str, who: str) -> str:
        try:
            vrs = [owner[n].vr for n in dep_names]
        except KeyError as exc:
            raise BuildError(f"{src.name}: {what} of {who} names unknown variable {exc}") from exc
        return " ".join(str(vr) for vr in dict.fromkeys(vrs))

    outs = [v for v in variables if v.entries[0].causality == "output"]

    def union(v: Fmi3Variable, field: str) -> tuple[str, ...]:
        return tuple(dict.fromkeys(n for m in v.entries for n in getattr(m, field)))

    for v in outs:
        ET.SubElement(ms, "Output", valueReference=str(v.vr),
                      dependencies=deps(union(v, "depends_on"), "dependencies", v.name))
    for v in outs:
        if v.entries[0].initial in ("calculated", "approx"):
            ET.SubElement(ms, "InitialUnknown", valueReference=str(v.vr),
                          dependencies=deps(union(v, "init_depends_on"), "initial dependencies", v.name))
    _indent(root)
    buf = io.BytesIO()
    ET.ElementTree(root).write(buf, encoding="UTF-8", xml_declaration=True)
    return buf.getvalue()


# ---------------------------------------------------------------------- archive
ENTRY_TEMPLATE = '''"""Entry module of the {name} FMU (generated by the fuzzycosim builder).

The project's code is vendored as the package ``{pkg}`` in ``resources/{pkg}/`` (its
imports of the project's packages rewritten to ``{pkg}.<package>``); this module
registers that package once per process and names the slave class. The FMU runtime
(``fuzzycosim_runtime.py``) imports this file and instantiates ``SLAVE_CLASS``.
"""

import importlib.util
import pathlib
import sys

_PKG = "{pkg}"


def _package():
    mod = sys.modules.get(_PKG)
    if mod is None:
        root = pathlib.Path(__file__).resolve().parent / _PKG
        spec = importlib.util.spec_from_file_location(_PKG, root / "__init__.py",
                                                      submodule_search_locations=[str(root)])
        mod = importlib.util.module_from_spec(spec)
        sys.modules[_PKG] = mod
        try:
            spec.loader.exec_module(mod)
        except BaseException:
            del sys.modules[_PKG]
            raise
    return mod


_package()
from {pkg}.fmus.{folder}.model import {cls} as SLAVE_CLASS  # noqa: E402
'''

#: appended when pythonfmu's wrapper is shipped (``--runtime pythonfmu``): that wrapper re-executes this file at every
#: ``fmi2Instantiate``, releases one reference too many to its globals each time, and
#: looks the slave class up as a subclass of a module-level ``Fmi2Slave``.
PYTHONFMU_ENTRY = '''
import ctypes  # noqa: E402

ctypes.pythonapi.Py_IncRef(ctypes.py_object(globals()))
Fmi2Slave = SLAVE_CLASS


class {name}(Fmi2Slave):
    """{description}"""
'''

_ZIP_DATE = (2020, 1, 1, 0, 0, 0)


def _write(zf: zipfile.ZipFile, arc: str, data: bytes) -> None:
    info = zipfile.ZipInfo(arc, date_time=_ZIP_DATE)
    info.compress_type = zipfile.ZIP_DEFLATED
    info.external_attr = 0o644 << 16
    zf.writestr(info, data)


def _documentation(src: FmuSource) -> bytes:
    readme = src.path / "readme.md"
    text = readme.read_text(encoding="utf-8") if readme.exists() else src.cls.fmu_description
    return (
        "<!DOCTYPE html>\n<html><head><meta charset='utf-8'><title>"
        f"{html.escape(src.name)}</title></head><body><pre>{html.escape(text)}</pre></body></html>\n"
    ).encode()


def _binaries3(src: FmuSource) -> dict[str, bytes]:
    """``{archive path: bytes}`` of an FMI 3.0 FMU's binaries (the runtime's FMI 3.0 layer)."""
    out: dict[str, bytes] = {}
    try:
        for plat, tuple_ in FMI3_PLATFORMS.items():
            if plat == "win64" and not _win64_runtime_available():
                _warn_no_win64()
                continue
            out[f"binaries/{tuple_}/{src.name}{fcs_runtime.PLATFORMS[plat][1]}"] = fcs_runtime.compile_binary(
                src.name, plat, "3.0")
    except fcs_runtime.RuntimeBuildError as exc:
        raise BuildError(f"{src.name}: {exc}") from None
    return out


def _binaries(src: FmuSource, runtime: str) -> tuple[dict[str, bytes], bool]:
    """``{archive path: bytes}`` of the FMU's binaries for the chosen runtime, and whether they
    are pythonfmu's wrapper (whose entry-module conventions the archive must then follow).
    The project's runtime never ships with pythonfmu's wrapper beside it: without MinGW-w64
    the FMU has no win64 binary (:func:`_warn_no_win64`)."""
    wrapper = Path(pythonfmu.__file__).resolve().parent / "resources" / "binaries"
    prebuilt = {lib.parent.name: lib for lib in sorted(wrapper.rglob("*")) if lib.suffix in {".so", ".dll", ".dylib"}}
    out: dict[str, bytes] = {}
    if runtime == "pythonfmu":
        for plat, lib in prebuilt.items():
            out[f"binaries/{plat}/{src.name}{lib.suffix}"] = lib.read_bytes()
        return out, True
    try:
        out[f"binaries/linux64/{src.name}.so"] = fcs_runtime.compile_binary(src.name, "linux64")
        if _win64_runtime_available():
            out[f"binaries/win64/{src.name}.dll"] = fcs_runtime.compile_binary(src.name, "win64")
        else:
            _warn_no_win64()
    except fcs_runtime.RuntimeBuildError as exc:
        raise BuildError(f"{src.name}: {exc}") from None
    return out, False


def build_fmu(src: FmuSource, out_dir: Path, *, force: bool = False, runtime: str = "fuzzycosim",
              fmi_version: str = "2.0") -> BuildResult:
    """Build ``out_dir/<Name>.fmu`` unless it is up to date.

    Parameters
    ----------
    src : FmuSource
        The FMU source.
    out_dir : Path
        Destination folder (created).
    force : bool
        Rebuild even when the content hash is unchanged.
    runtime : {"fuzzycosim", "pythonfmu"}
        The binaries: the project's C runtime (compiled here) or pythonfmu's wrapper.
    fmi_version : {"2.0", "3.0"}
        The FMI version of the FMU (3.0 needs the project's runtime).

    Raises
    ------
    BuildError
        Invalid metadata, or the runtime cannot be compiled (no C compiler).
    """
    if runtime not in RUNTIMES:
        raise BuildError(f"unknown runtime {runtime!r}; choose one of {', '.join(RUNTIMES)}")
    if fmi_version not in FMI_VERSIONS:
        raise BuildError(f"unknown FMI version {fmi_version!r}; choose one of {', '.join(FMI_VERSIONS)}")
    if fmi_version == "3.0" and runtime != "fuzzycosim":
        raise BuildError("FMI 3.0 FMUs need the project's runtime (pythonfmu's wrapper is FMI 2.0 only)")
    fmi3 = fmi_version == "3.0"
    digest = source_digest(src, runtime, fmi_version)
    target = out_dir / f"{src.name}.fmu"
    if not force and _built_digest(target) == digest:
        return BuildResult(src.name, target, False, digest)
    out_dir.mkdir(parents=True, exist_ok=True)
    pkg = f"fcs_{src.folder}_{code_digest(src, runtime)[:8]}"
    entry_name = f"{pkg}_entry"
    xml = model_description_xml3(src, digest) if fmi3 else model_description_xml(src, digest, runtime)
    binaries, wrapper_used = (_binaries3(src), False) if fmi3 else _binaries(src, runtime)
    entry = ENTRY_TEMPLATE.format(name=src.name, pkg=pkg, folder=src.folder, cls=src.cls.__name__)
    if wrapper_used:
        entry += PYTHONFMU_ENTRY.format(name=src.name, description=src.cls.fmu_description)
    reqs = requirements(src)
    tmp = target.with_suffix(f".fmu.{os.getpid()}.part")  # concurrent builders never share a file
    with zipfile.ZipFile(tmp, "w") as zf:
        _write(zf, "modelDescription.xml", xml)
        for arc, data in binaries.items():
            _write(zf, arc, data)
        if runtime == "fuzzycosim":
            cfg = fcs_runtime.runtime_config(guid_of(src, digest), entry_name, _interpreter())
            _write(zf, "resources/runtime.cfg", cfg)
            _write(zf, "resources/fuzzycosim_runtime.py", fcs_runtime.BOOTSTRAP.read_bytes())
        if not fmi3:
            _write(zf, "resources/slavemodule.txt", entry_name.encode())
        _write(zf, f"resources/{entry_name}.py", entry.encode())
        _write(zf, f"resources/{pkg}/__init__.py",
               f'"""The {src.name} FMU\'s vendored code (generated by the fuzzycosim builder)."""\n'.encode())
        for f, arc in _code_files(src):
            data = f.read_bytes()
            if f.suffix == ".py":
                data = vendor_source(data.decode("utf-8"), pkg, arc).encode("utf-8")
            _write(zf, f"resources/{pkg}/{arc}", data)
        for arc, f in sorted(src.resource_files.items()):
            _write(zf, f"resources/{arc}", f.read_bytes())
        _write(zf, "resources/requirements.txt", ("\n".join(reqs) + "\n").encode())
        _write(zf, "resources/build-hash.txt", digest.encode())
        _write(zf, "documentation/index.html", _documentation(src))
    tmp.replace(target)
    logger.info("built %s (FMI %s, %s, %s runtime)", target, fmi_version, digest[:8], runtime)
    return BuildResult(src.name, target, True, digest)


def build_all(out_dir: Path, *, force: bool = False, only: list[str] | None = None,
              runtime: str = "fuzzycosim", fmi_version: str = "2.0",
              on_result: Callable[[BuildResult], None] | None = None) -> list[BuildResult]:
    """Build every FMU source (or those named in ``only``) into ``out_dir``.

    What is built is said as it happens on the ``fuzzycosim.progress`` logger ("building
    17 FMUs", then one line per FMU built); ``on_result``, if given, is called with each result
    in turn instead of that line (the caller reports).

    ``out_dir`` is the folder of the FMUs themselves for either FMI version (the command
    line puts the FMI 3.0 ones in ``build/fmus/3.0``, :data:`FMI3_SUBDIR`).
    """
    _NO_WIN64["warned"] = False
    sources = discover_sources()
    if only:
        unknown = set(only) - {s.name for s in sources}
        if unknown:
            raise BuildError(f"unknown FMU(s) {sorted(unknown)}; known: {[s.name for s in sources]}")
        sources = [s for s in sources if s.name in only]
    stale = sources if force else [s for s in sources if _built_digest(out_dir / f"{s.name}.fmu")
                                   != source_digest(s, runtime, fmi_version)]
    if stale:
        progress.info("building %d FMU%s (FMI %s) into %s", len(stale), "s" * (len(stale) != 1), fmi_version, out_dir)
    results = []
    for s in sources:
        t0 = time.perf_counter()
        r = build_fmu(s, out_dir, force=force, runtime=runtime, fmi_version=fmi_version)
        if on_result is not None:  # the caller reports each FMU
            on_result(r)
        elif r.rebuilt:
            progress.info("  built %-24s %4.1f s  %s", r.name, time.perf_counter() - t0, r.path.name)
        results.append(r)
    index = {r.name: {"path": str(r.path.name), "digest": r.digest} for r in results}
    (out_dir / "index.json").write_text(json.dumps(index, indent=2, sort_keys=True) + "\n")
    return results
