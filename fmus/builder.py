"""Build every FMU source under ``fmus/`` into a compliant FMI 2.0 co-simulation FMU.

pythonfmu provides the runtime (its ``Fmi2Slave`` class and the prebuilt C wrapper
that embeds the Python interpreter); this module assembles the archive itself so that
the model description is complete and valid, which pythonfmu's own builder does not
achieve (fmpy's validator rejects its output: no InitialUnknowns, no units, no
dependencies).

Layout of a built FMU::

    modelDescription.xml            written from the slave's variable metadata
    binaries/linux64/<Name>.so      pythonfmu's wrapper (and win64/<Name>.dll)
    resources/slavemodule.txt       name of the entry module
    resources/<pkg>.py              generated entry module (see ENTRY_TEMPLATE)
    resources/<pkg>/controllers/    the project's own code, vendored
    resources/<pkg>/fmus/...        the FMU's folder and fmus/common
    resources/pythonfmu/            pythonfmu's Python runtime
    resources/requirements.txt      third-party packages the code imports
    resources/build-hash.txt        content hash of everything above
    documentation/index.html        the FMU's readme

``<pkg>`` is ``fcs_<name>_<hash8>``: unique per FMU and per source version. The entry
module imports the vendored code with a private ``sys.modules`` view and files the
loaded modules under ``<pkg>.`` names afterwards, so two FMUs (or two versions of one)
in one process never share or replace each other's ``controllers`` or ``fmus`` modules.

A build is skipped when the content hash of an FMU's inputs is unchanged.
"""

from __future__ import annotations

import hashlib
import html
import importlib
import inspect
import io
import json
import logging
import os
import re
import uuid
import zipfile
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree as ET

import pythonfmu

from fmus.common.slave import FuzzySlave

__all__ = [
    "BuildError",
    "BuildResult",
    "FmuSource",
    "build_all",
    "build_fmu",
    "discover_sources",
    "model_description_xml",
    "unit_definitions",
]

logger = logging.getLogger(__name__)

FMUS_DIR = Path(__file__).resolve().parent
ROOT = FMUS_DIR.parent
BUILDER_VERSION = "3"
REQUIREMENTS = ["numpy", "scipy"]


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
        modname = f"fmus.{folder}.model"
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
    return files


def source_digest(src: FmuSource) -> str:
    """Content hash of the FMU's code, the builder and the pythonfmu runtime."""
    h = hashlib.sha256()
    h.update(f"builder {BUILDER_VERSION} pythonfmu {pythonfmu.__version__}\n".encode())
    h.update(Path(__file__).read_bytes())
    for f, arc in _code_files(src):
        h.update(arc.encode() + b"\0" + f.read_bytes() + b"\0")
    for arc, f in sorted(src.resource_files.items()):
        h.update(arc.encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()


# ---------------------------------------------------------------------- model description
def _indent(el: ET.Element) -> None:
    ET.indent(el, space="  ")


def model_description_xml(src: FmuSource, digest: str) -> bytes:
    """The complete ``modelDescription.xml`` of an FMU source.

    Every variable gets causality, variability and (except inputs, where FMI 2.0
    forbids the attribute) initial; every Real a unit defined in UnitDefinitions;
    ``ModelStructure`` lists Outputs with their direct-feedthrough dependencies and
    InitialUnknowns (all outputs, ``initial="calculated"``).
    """
    slave = src.cls(instance_name="builder", resources=str(src.path))
    meta = slave.meta
    guid = str(uuid.uuid5(uuid.NAMESPACE_URL, f"fuzzycosim:{src.name}:{digest}"))
    root = ET.Element(
        "fmiModelDescription",
        {
            "fmiVersion": "2.0",
            "modelName": src.name,
            "guid": "{" + guid + "}",
            "description": src.cls.fmu_description,
            "version": src.cls.fmu_version,
            "generationTool": f"fuzzycosim builder {BUILDER_VERSION} (pythonfmu {pythonfmu.__version__})",
            "variableNamingConvention": "structured",
            "numberOfEventIndicators": "0",
        },
    )
    ET.SubElement(
        root,
        "CoSimulation",
        {
            "modelIdentifier": src.name,
            "needsExecutionTool": "false",
            "canHandleVariableCommunicationStepSize": "true",
            "canInterpolateInputs": "false",
            "canBeInstantiatedOnlyOncePerProcess": "false",
            "canNotUseMemoryManagementFunctions": "true",
            "canGetAndSetFMUstate": "true" if getattr(src.cls, "CAN_SAVE_STATE", True) else "false",
            "canSerializeFMUstate": "true" if getattr(src.cls, "CAN_SAVE_STATE", True) else "false",
            "providesDirectionalDerivative": "false",
        },
    )
    units = {m.unit for m in meta if m.kind == "Real" and m.unit}
    missing = [m.name for m in meta if m.kind == "Real" and not m.unit]
    if missing:
        raise BuildError(f"{src.name}: Real variables without a unit: {missing}")
    root.append(unit_definitions(units))
    cats = ET.SubElement(root, "LogCategories")
    for name, desc in slave.log_categories.items():
        ET.SubElement(cats, "Category", name=name, description=desc)
    ET.SubElement(
        root,
        "DefaultExperiment",
        startTime="0.0",
        stopTime=repr(float(src.cls.default_stop)),
        stepSize=repr(float(src.cls.default_step)),
    )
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
        if m.kind == "Real":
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


# ---------------------------------------------------------------------- archive
ENTRY_TEMPLATE = '''"""Entry module of the {name} FMU (generated by the fuzzycosim builder).

The project's code is vendored under ``{pkg}/`` and imported with a private view of
``sys.modules``; afterwards its modules are filed as ``{pkg}.<module>`` so that other
FMUs in the same process keep their own ``controllers`` and ``fmus`` packages.

pythonfmu's wrapper re-executes this file, with the module's globals, at every
``fmi2Instantiate`` and releases one reference too many to those globals each time;
the ``Py_IncRef`` below compensates, and the vendored code is imported only once.
"""

import ctypes
import importlib
import pathlib
import sys

ctypes.pythonapi.Py_IncRef(ctypes.py_object(globals()))

_ROOT = str(pathlib.Path(__file__).resolve().parent / "{pkg}")
_OWN = {own!r}


def _load():
    saved = {{k: sys.modules.pop(k) for k in list(sys.modules) if k.split(".")[0] in _OWN}}
    sys.path.insert(0, _ROOT)
    try:
        return importlib.import_module("fmus.{folder}.model")
    finally:
        sys.path.remove(_ROOT)
        for k in list(sys.modules):
            if k.split(".")[0] in _OWN:
                sys.modules["{pkg}." + k] = sys.modules.pop(k)
        sys.modules.update(saved)


_IMPL = globals().get("_IMPL") or _load()

# pythonfmu's wrapper locates the slave class by its base class named Fmi2Slave.
Fmi2Slave = getattr(_IMPL, "{cls}")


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


def build_fmu(src: FmuSource, out_dir: Path, *, force: bool = False) -> BuildResult:
    """Build ``out_dir/<Name>.fmu`` unless it is up to date.

    Parameters
    ----------
    src : FmuSource
        The FMU source.
    out_dir : Path
        Destination folder (created).
    force : bool
        Rebuild even when the content hash is unchanged.
    """
    digest = source_digest(src)
    target = out_dir / f"{src.name}.fmu"
    if not force and target.exists():
        try:
            with zipfile.ZipFile(target) as zf:
                if zf.read("resources/build-hash.txt").decode().strip() == digest:
                    return BuildResult(src.name, target, False, digest)
        except (KeyError, zipfile.BadZipFile):
            pass
    out_dir.mkdir(parents=True, exist_ok=True)
    pkg = f"fcs_{src.folder}_{digest[:8]}"
    xml = model_description_xml(src, digest)
    entry = ENTRY_TEMPLATE.format(
        name=src.name, pkg=pkg, folder=src.folder, cls=src.cls.__name__,
        description=src.cls.fmu_description, own=("controllers", "fmus", *src.extra_packages),
    )
    runtime = Path(pythonfmu.__file__).resolve().parent
    binaries = runtime / "resources" / "binaries"
    tmp = target.with_suffix(f".fmu.{os.getpid()}.part")  # concurrent builders never share a file
    with zipfile.ZipFile(tmp, "w") as zf:
        _write(zf, "modelDescription.xml", xml)
        for lib in sorted(binaries.rglob("*")):
            if lib.suffix in {".so", ".dll", ".dylib"}:
                plat = lib.parent.name
                _write(zf, f"binaries/{plat}/{src.name}{lib.suffix}", lib.read_bytes())
        _write(zf, "resources/slavemodule.txt", pkg.encode())
        _write(zf, f"resources/{pkg}.py", entry.encode())
        for f, arc in _code_files(src):
            _write(zf, f"resources/{pkg}/{arc}", f.read_bytes())
        for arc, f in sorted(src.resource_files.items()):
            _write(zf, f"resources/{arc}", f.read_bytes())
        for f in sorted(runtime.glob("*.py")):
            _write(zf, f"resources/pythonfmu/{f.name}", f.read_bytes())
        reqs = [*REQUIREMENTS, *getattr(src.cls, "EXTRA_REQUIREMENTS", ())]
        _write(zf, "resources/requirements.txt", ("\n".join(reqs) + "\n").encode())
        _write(zf, "resources/build-hash.txt", digest.encode())
        _write(zf, "documentation/index.html", _documentation(src))
    tmp.replace(target)
    logger.info("built %s (%s)", target, digest[:8])
    return BuildResult(src.name, target, True, digest)


def build_all(out_dir: Path, *, force: bool = False, only: list[str] | None = None) -> list[BuildResult]:
    """Build every FMU source (or those named in ``only``) into ``out_dir``."""
    sources = discover_sources()
    if only:
        unknown = set(only) - {s.name for s in sources}
        if unknown:
            raise BuildError(f"unknown FMU(s) {sorted(unknown)}; known: {[s.name for s in sources]}")
        sources = [s for s in sources if s.name in only]
    results = [build_fmu(s, out_dir, force=force) for s in sources]
    index = {r.name: {"path": str(r.path.name), "digest": r.digest} for r in results}
    (out_dir / "index.json").write_text(json.dumps(index, indent=2, sort_keys=True) + "\n")
    return results
