"""SSP 1.0 both ways: write ``.ssp``/``.ssd``/``.ssv`` for a system, and read them back.

Written archives run unchanged in libcosim (``CosimExecution.from_ssp_file``), in
OMSimulator and in ecos: the base step is the OSP annotation
``osp:FixedStepAlgorithm/@baseStepSize`` of the ``DefaultExperiment`` (libcosim) and the
``oms:FixedStepMaster/@stepSize`` of the system, as OMSimulator's own export writes it; the
names of the description and its system are identifiers (``pendulum_ffb``: OMSimulator
refuses others), the system's own name travels in the study annotation; every component's
parameters form one parameter set named after the system (SSP 1.0 puts no condition on a
set's name, so the ``.ssv`` of every component carries the same), which ecos applies with
``--parameterSet NAME`` and libcosim by default.
What only this orchestrator uses (algorithm, decimations, recording, metrics, plots)
travels in an annotation of type ``org.fuzzycosim.study`` that other tools ignore (read
also under its former name ``org.fuzzycosim.scenario``: "scenario" now means a timed-event
file only). Components carry no annotations (OMSimulator refuses ``ssd:Annotations`` in a
component): a decimated component's rate is the study's, and a host without it steps
every component at the base step. A component's ``osp:StepSizeHint`` of another tool's
file is read.

Reading supports: ``ssd:System`` with ``ssd:Elements/ssd:Component`` (FMU sources),
``ssd:Connectors`` (kinds and types), ``ssd:ParameterBindings`` (external ``.ssv`` or
inline ``ssd:ParameterValues``), ``ssd:Connections`` with ``ssc:LinearTransformation``,
unit conversion between connectors whose units differ in ``ssd:Units`` only by factor
and offset, ``ssd:DefaultExperiment`` and the annotations above. Any other element is
an error naming it and its line, never silently ignored. Files are checked against the
SSP 1.0 schemas that fmpy ships.
"""

from __future__ import annotations

import json
import logging
import math
import re
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lxml import etree

from .archive import safe_extract
from .binding import BoundSystem
from .errors import SystemStructureError
from .fmu import fmi3_elements
from .safeio import make_folder, open_new
from .structure import Component, Connection, MetricSpec, PlotSpec, Study, SystemStructure, _local_path

__all__ = [
    "SSD",
    "SSC",
    "SSV",
    "SSM",
    "OSP",
    "FCS",
    "SspPackage",
    "read_ssd",
    "read_ssp",
    "safe_extract",
    "write_ssd",
    "write_ssp",
    "write_ssv",
    "ssp_ident",
]

logger = logging.getLogger(__name__)

SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
SSM = "http://ssp-standard.org/SSP1/SystemStructureParameterMapping"
OSP = "http://opensimulationplatform.com/SSP/OSPAnnotations"
#: OMSimulator's annotation namespace (its fixed-step master's step size is read)
OMS = "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"
FCS = "urn:fuzzycosim:study"
FCS_OLD = "urn:fuzzycosim:scenario"  # archives written before the annotation was renamed
NSMAP = {"ssd": SSD, "ssc": SSC, "ssv": SSV, "osp": OSP, "oms": OMS, "fcs": FCS}
# libcosim's parser (boost property tree) takes a namespace declaration on
# osp:Algorithm for an algorithm element: every prefix is declared on the root.
FMU_TYPE = "application/x-fmu-sharedlibrary"


def _q(ns: str, tag: str) -> str:
    return f"{{{ns}}}{tag}"


def _schema_dir() -> Path:
    import fmpy.ssp

    return Path(fmpy.ssp.__file__).resolve().parent / "schema"


_SCHEMAS: dict[str, etree.XMLSchema] = {}


def _schema(name: str) -> etree.XMLSchema:
    if name not in _SCHEMAS:
        _SCHEMAS[name] = etree.XMLSchema(file=str(_schema_dir() / name))
    return _SCHEMAS[name]


def validate_xml(root: etree._Element, schema: str, where: str) -> None:
    """Validate against an SSP 1.0 schema; raise SystemStructureError with the first problems."""
    sch = _schema(schema)
    if not sch.validate(root):
        errs = [f"line {e.line}: {e.message}" for e in list(sch.error_log)[:3]]
        raise SystemStructureError(f"{where}: does not conform to {schema}: " + "; ".join(errs))


# ---------------------------------------------------------------------- writing
_BASE_KEYS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


_NOT_IDENT = re.compile(r"[^A-Za-z0-9_]")


def ssp_ident(name: str) -> str:
    """``name`` as an identifier (``[A-Za-z_][A-Za-z0-9_]*``): every other character becomes
    ``_`` and a leading digit gets a ``_`` before it (``pendulum-ffb`` -> ``pendulum_ffb``).

    OMSimulator takes the names of ``ssd:SystemStructureDescription`` and ``ssd:System``
    as identifiers of its model and system and refuses a file whose names are not.
    """
    ident = _NOT_IDENT.sub("_", name)
    return ident if ident and not ident[0].isdigit() else "_" + ident


def _oms_master(sysel: etree._Element, step: float) -> None:
    """OMSimulator's co-simulation master on a system, as its own SSP export writes it
    (``ssc:Annotation type="org.openmodelica"`` at the end of ``ssd:System``): a fixed-step
    master (``oms-ma``) at the base step; the tolerances are OMSimulator's defaults and
    matter to no fixed-step master."""
    anns = etree.SubElement(sysel, _q(SSD, "Annotations"))
    a = etree.SubElement(anns, _q(SSC, "Annotation"), type="org.openmodelica")
    info = etree.SubElement(etree.SubElement(a, _q(OMS, "Annotations")), _q(OMS, "SimulationInformation"))
    etree.SubElement(info, _q(OMS, "FixedStepMaster"), description="oms-ma", stepSize=repr(float(step)),
                     absoluteTolerance="0.0001", relativeTolerance="0.0001")


def _unit_element(parent: etree._Element, name: str, unit: Any) -> None:
    """``ssc:Unit`` from an fmpy ``Unit`` of the FMUs' UnitDefinitions."""
    u = etree.SubElement(parent, _q(SSC, "Unit"), name=name)
    b = unit.baseUnit if unit is not None else None
    attrs = {}
    if b is not None:
        attrs = {k: str(getattr(b, k)) for k in _BASE_KEYS if getattr(b, k)}
        if b.factor != 1.0:
            attrs["factor"] = repr(b.factor)
        if b.offset != 0.0:
            attrs["offset"] = repr(b.offset)
    etree.SubElement(u, _q(SSC, "BaseUnit"), attrs)


def write_ssv(name: str, values: dict[str, tuple[str, float | int | bool | str]]) -> bytes:
    """A parameter set (``.ssv``): ``{variable: (type, value)}``, any FMI 2.0 type."""
    root = etree.Element(_q(SSV, "ParameterSet"), nsmap={"ssv": SSV}, version="1.0", name=name)
    params = etree.SubElement(root, _q(SSV, "Parameters"))
    for var, (kind, value) in values.items():
        p = etree.SubElement(params, _q(SSV, "Parameter"), name=var)
        if kind == "Real":
            text = repr(float(value))
        elif kind == "Boolean":
            text = "true" if value in (True, 1, 1.0, "true") else "false"
        elif kind == "String":
            text = str(value)
        elif kind == "Enumeration" and isinstance(value, str) and not value.lstrip("-").isdigit():
            text = value  # an item's name, as SSP writes enumeration values
        else:  # Integer, Enumeration by value
            text = str(int(value))
        etree.SubElement(p, _q(SSV, kind), value=text)
    validate_xml(root, "SystemStructureParameterValues.xsd", f"parameter set {name}")
    return etree.tostring(root, pretty_print=True, xml_declaration=True, encoding="UTF-8")


def write_ssd(
    system: SystemStructure,
    model_descriptions: dict[str, Any],
    sources: dict[str, str],
    ssv_files: dict[str, str],
) -> bytes:
    """The ``SystemStructure.ssd`` of a system.

    Parameters
    ----------
    system : SystemStructure
        The system.
    model_descriptions : dict
        ``{component: fmpy ModelDescription}`` (connectors are written from them).
    sources : dict
        ``{component: path of the FMU relative to the .ssd}``.
    ssv_files : dict
        ``{component: path of its .ssv relative to the .ssd}`` (components with parameters).
    """
    ident = ssp_ident(system.name)
    root = etree.Element(_q(SSD, "SystemStructureDescription"), nsmap=NSMAP, version="1.0", name=ident)
    sysel = etree.SubElement(root, _q(SSD, "System"), name=ident)
    if system.description:
        sysel.set("description", " ".join(system.description.split()))
    elements = etree.SubElement(sysel, _q(SSD, "Elements"))
    units: dict[str, Any] = {}
    enums: dict[str, list[tuple[str, Any]]] = {}
    odd = [n for n in system.components if ssp_ident(n) != n]
    if odd:  # kept as they are: connections, records and plots name them
        logger.warning("system %s: component names %s are not identifiers; OMSimulator will refuse the file",
                       system.name, ", ".join(odd))
    for name in system.components:
        md = model_descriptions[name]
        defs = {u.name: u for u in md.unitDefinitions}
        el = etree.SubElement(elements, _q(SSD, "Component"), name=name, type=FMU_TYPE,
                              source=sources[name])
        conns = etree.SubElement(el, _q(SSD, "Connectors"))
        # FMI 3.0: one connector per scalar or array element, typed as SSP 1.0 (FMI 2.0) types
        scalars = fmi3_elements(md).values() if md.fmiVersion == "3.0" else md.modelVariables
        for v in scalars:
            if v.causality not in ("input", "output", "parameter") or v.type in ("Binary", "Clock"):
                continue
            c = etree.SubElement(conns, _q(SSD, "Connector"), name=v.name, kind=v.causality)
            attrs = {}
            if v.type == "Real" and v.unit:
                attrs["unit"] = v.unit
                units.setdefault(v.unit, defs.get(v.unit))
            elif v.type == "Enumeration" and v.declaredType is not None:
                attrs["name"] = v.declaredType.name  # declared in ssd:Enumerations
                enums.setdefault(v.declaredType.name, [(i.name, i.value) for i in v.declaredType.items])
            etree.SubElement(c, _q(SSC, v.type), attrs)
        if name in ssv_files:
            pb = etree.SubElement(el, _q(SSD, "ParameterBindings"))
            etree.SubElement(pb, _q(SSD, "ParameterBinding"), source=ssv_files[name])
        # no ssd:Annotations here: OMSimulator refuses them in a component (decimations
        # travel in the study annotation)
    if system.connections:
        cs = etree.SubElement(sysel, _q(SSD, "Connections"))
        for c in system.connections:
            e = etree.SubElement(cs, _q(SSD, "Connection"), startElement=c.source_instance,
                                 startConnector=c.source_variable, endElement=c.target_instance,
                                 endConnector=c.target_variable)
            if c.explicit or c.factor != 1.0 or c.offset != 0.0:
                etree.SubElement(e, _q(SSC, "LinearTransformation"), factor=repr(c.factor),
                                 offset=repr(c.offset))
    _oms_master(sysel, system.step_size)
    if enums:
        ee = etree.SubElement(root, _q(SSD, "Enumerations"))
        for ename in sorted(enums):
            en = etree.SubElement(ee, _q(SSC, "Enumeration"), name=ename)
            for item, value in enums[ename]:
                etree.SubElement(en, _q(SSC, "Item"), name=str(item), value=str(value))
    if units:
        ue = etree.SubElement(root, _q(SSD, "Units"))
        for u in sorted(units):
            _unit_element(ue, u, units[u])
    de = etree.SubElement(root, _q(SSD, "DefaultExperiment"), startTime=repr(float(system.start_time)),
                          stopTime=repr(system.stop_time))
    anns = etree.SubElement(de, _q(SSD, "Annotations"))
    a = etree.SubElement(anns, _q(SSC, "Annotation"), type="com.opensimulationplatform")
    alg = etree.SubElement(a, _q(OSP, "Algorithm"))
    etree.SubElement(alg, _q(OSP, "FixedStepAlgorithm"), baseStepSize=repr(system.step_size))
    a2 = etree.SubElement(anns, _q(SSC, "Annotation"), type="org.fuzzycosim.study")
    sc = etree.SubElement(a2, _q(FCS, "Study"), algorithm=system.study.algorithm)
    sc.text = etree.CDATA(json.dumps(_study_extras(system), indent=1))
    validate_xml(root, "SystemStructureDescription.xsd", f"system {system.name}")
    return etree.tostring(root, pretty_print=True, xml_declaration=True, encoding="UTF-8")


def _study_extras(system: SystemStructure) -> dict[str, Any]:
    """The study annotation's JSON: what only this orchestrator reads back."""
    return {
        "name": system.name,  # the SSD's names are identifiers (ssp_ident)
        "description": system.description,
        "decimation": {n: c.decimation for n, c in system.components.items() if c.decimation != 1},
        "record": system.study.record,
        "record_decimation": system.study.record_decimation,
        "metrics": [m.__dict__ for m in system.study.metrics],
        "plots": [p.__dict__ for p in system.study.plots],
    }


@dataclass
class SspPackage:
    """What ``write_ssp`` produced."""

    path: Path
    ssd: bytes


def write_ssp(
    bound: BoundSystem,
    out: Path,
    extra_parameters: dict[str, dict[str, float]] | None = None,
) -> SspPackage:
    """Pack a system into ``out`` (``.ssp``): ``SystemStructure.ssd``, ``.ssv`` and FMUs.

    Parameters
    ----------
    bound : BoundSystem
        The system bound to its FMUs (:func:`~.binding.bind`): the FMUs packed and the
        model descriptions the connectors are written from.
    out : Path
        Archive to write.
    extra_parameters : dict, optional
        ``{component: {variable: value}}`` merged over the system's parameter sets
        (the designed gains).
    """
    system = bound.system
    mds, sources, ssvs, files = {}, {}, {}, {}
    for name, comp in system.components.items():
        fmu = bound.images[name].path
        md = bound.images[name].md
        mds[name] = md
        arc = f"resources/{Path(fmu).name}"
        sources[name] = arc
        files[arc] = Path(fmu).read_bytes()
        values = dict(comp.parameters)
        values.update((extra_parameters or {}).get(name, {}))
        if values:
            types = {n: v.type for n, v in bound.images[name].variables.items()}  # FMI 3.0: by element
            for var in values:
                if var not in types:
                    raise SystemStructureError(
                        f"system {system.name}: parameter binding {name}.{var}: FMU {comp.fmu} "
                        "has no such variable"
                    )
            ssv_arc = f"resources/{name}.ssv"
            ssvs[name] = ssv_arc
            # one set name across the components: hosts that apply a set by name (ecos's
            # --parameterSet) apply the whole system's parameters
            files[ssv_arc] = write_ssv(system.name, {k: (types[k], v) for k, v in values.items()})
    ssd = write_ssd(system, mds, sources, ssvs)
    make_folder(out.parent, "output folder")
    tmp = out.with_suffix(".ssp.part")
    with open_new(tmp, "wb") as fh, zipfile.ZipFile(fh, "w", zipfile.ZIP_DEFLATED) as zf:  # a link there: removed
        zf.writestr("SystemStructure.ssd", ssd)
        for arc, data in sorted(files.items()):
            zf.writestr(arc, data)
    tmp.replace(out)  # replaces a link at out, never follows it
    return SspPackage(out, ssd)


def _study_decimations(components: dict[str, Component], extras: dict[str, Any], where: str) -> None:
    """Apply the study annotation's ``{component: decimation}`` (written by :func:`write_ssd`;
    a component's own ``osp:StepSizeHint`` of another tool's file was read with it)."""
    table = extras.get("decimation", {})
    if not isinstance(table, dict):
        raise SystemStructureError(f"{where}: invalid org.fuzzycosim.study annotation (decimation is not a table)")
    for name, n in table.items():
        if name not in components:
            raise SystemStructureError(f"{where}: study annotation: decimation of unknown component {name!r}")
        if not isinstance(n, int) or isinstance(n, bool) or n < 1:
            raise SystemStructureError(f"{where}: study annotation: decimation of {name} is {n!r}, not an integer >= 1")
        components[name].decimation = n


# ---------------------------------------------------------------------- reading
_SUPPORTED_SYSTEM_CHILDREN = {"Elements", "Connections", "Connectors", "ParameterBindings", "Annotations"}
_SUPPORTED_ROOT_CHILDREN = {"System", "Units", "DefaultExperiment", "Annotations", "Enumerations"}


def _num(el: etree._Element, attr: str, where: str, default: str | None = None,
         kind: type = float) -> Any:
    """A numeric attribute, or a SystemStructureError naming the element, attribute and line."""
    raw = el.get(attr, default)
    try:
        value = kind(raw)
    except (TypeError, ValueError):
        raise SystemStructureError(
            f"{where} line {el.sourceline}: attribute {attr}={raw!r} of <{_local(el)}> is not a number"
        ) from None
    if kind is float and not math.isfinite(value):
        raise SystemStructureError(
            f"{where} line {el.sourceline}: attribute {attr}={raw!r} of <{_local(el)}> is not finite"
        )
    return value


def _local(el: etree._Element) -> str:
    return etree.QName(el).localname


#: what the SSP features this reader refuses are, in the words of their error message
_FEATURES = {
    "SignalDictionaries": "signal dictionaries are",
    "SignalDictionaryReference": "signal dictionary references are",
    "SSDVariant": "SSD variants are",
    "BooleanMappingTransformation": "Boolean mappings on connections are",
    "IntegerMappingTransformation": "Integer mappings on connections are",
    "EnumerationMappingTransformation": "Enumeration mappings on connections are",
}


def _unsupported(el: etree._Element, where: str) -> SystemStructureError:
    local = etree.QName(el).localname
    what = _FEATURES.get(local, f"element <{local}> is")
    return SystemStructureError(f"{where} line {el.sourceline}: {what} not supported (<{local}>)")


#: annotation types the reader understands; the others are listed at debug level
_KNOWN_ANNOTATIONS = ("com.opensimulationplatform", "org.fuzzycosim.study", "org.fuzzycosim.scenario",
                      "org.openmodelica")


def _note_annotations(el: etree._Element | None, where: str) -> None:
    """Log (debug) the annotations of ``el`` this reader does not interpret."""
    anns = el.find(_q(SSD, "Annotations")) if el is not None else None
    for a in anns.findall(_q(SSC, "Annotation")) if anns is not None else []:
        if a.get("type") not in _KNOWN_ANNOTATIONS:
            logger.debug("%s line %s: annotation of type %r ignored", where, a.sourceline, a.get("type"))


def _parse_xml(path: Path, data: bytes | None = None) -> etree._Element:
    try:
        parser = etree.XMLParser(resolve_entities=False, no_network=True)
        tree = etree.fromstring(data, parser) if data is not None else etree.parse(str(path), parser).getroot()
    except etree.XMLSyntaxError as exc:
        raise SystemStructureError(f"{path.name}: malformed XML: {exc}") from None
    except OSError as exc:
        raise SystemStructureError(f"{path}: cannot read ({exc})") from None
    dtd = tree.getroottree().docinfo.internalDTD
    if dtd is not None and (list(dtd.iterentities()) or list(dtd.elements())):
        raise SystemStructureError(f"{path.name}: a document type with declarations (entities) is not accepted")
    return tree


#: SSP 2.0 types that mean what an SSP 1.0 (FMI 2.0) type means: read as that type
_SSP2_TYPES = {"Float64": "Real", "Float32": "Real",
               **{f"{u}Int{n}": "Integer" for u in ("", "U") for n in (8, 16, 32, 64)}}
#: SSP 2.0 types without an SSP 1.0 meaning
_SSP2_REFUSED = ("Binary", "Clock")


def _read_version(root: etree._Element, where: str) -> str:
    """Check the ``version`` of an SSP document and return it; an SSP 2.x document is read
    in place as 1.0 where the meaning is the same (same namespaces; its FMI 3.0 types
    ``Float64``, ``Float32``, ``Int8`` ... ``UInt64`` become Real and Integer), so that the
    SSP 1.0 schemas and the rest of the reader apply.

    Raises
    ------
    SystemStructureError
        A version other than 1.x or 2.x, or an SSP 2.0 type without a 1.0 meaning (Binary, Clock).
    """
    version = str(root.get("version", ""))
    major = version.split(".", 1)[0]
    if major == "1":
        return version
    if major != "2":
        raise SystemStructureError(f"{where}: SSP version {version!r} is not supported (1.x and 2.x are read)")
    for el in root.iter():
        if not isinstance(el.tag, str):
            continue
        q = etree.QName(el)
        if q.namespace in (SSC, SSV):
            if q.localname in _SSP2_TYPES:
                el.tag = _q(q.namespace, _SSP2_TYPES[q.localname])
            elif q.localname in _SSP2_REFUSED:
                raise SystemStructureError(
                    f"{where} line {el.sourceline}: type {q.localname} (SSP 2.0) is not supported"
                )
        if q.namespace in (SSD, SSV, SSM) and str(el.get("version", "")).startswith("2."):
            el.set("version", "1.0")
    logger.debug("%s: SSP %s read as SSP 1.0 (same namespaces; 2.0 types mapped to 1.0 types)", where, version)
    return version


#: the SSP 1.0 schemas' Integer (``xs:int``)
_XS_INT = (-(2**31), 2**31 - 1)


def _validate_read(root: etree._Element, schema: str, where: str, version: str) -> None:
    """:func:`validate_xml` of a document as read; in an SSP 2.x document, whose 64-bit and
    unsigned integers were read in place as SSP 1.0 Integers (``xs:int``), an integer value
    beyond ``xs:int`` is validated as 0 (it is an Int64/UInt64 value; the FMU's type bounds it
    when it is set)."""
    wide = []
    if version.split(".", 1)[0] == "2":
        for el in root.iter(_q(SSV, "Integer"), _q(SSC, "Integer")):
            try:
                number = int(str(el.get("value")).strip())
            except ValueError:
                continue
            if not _XS_INT[0] <= number <= _XS_INT[1]:
                wide.append(el)
    if not wide:
        validate_xml(root, schema, where)
        return
    saved = [el.get("value") for el in wide]
    try:
        for el in wide:
            el.set("value", "0")
        validate_xml(root, schema, where)
    finally:
        for el, value in zip(wide, saved, strict=True):
            el.set("value", str(value))


def _read_ssv(path: Path, where: str) -> dict[str, float | str]:
    if not path.exists():
        raise SystemStructureError(f"{where}: parameter set {path.name} does not exist")
    root = _parse_xml(path)
    version = _read_version(root, path.name)
    _validate_read(root, "SystemStructureParameterValues.xsd", path.name, version)
    return _parameter_values(root, path.name)


#: one mapping entry: (target name, the transformation element or None, file for messages)
_MappingEntry = tuple[str, "etree._Element | None", str]
PARAMETER_SET_TYPE = "application/x-ssp-parameter-set"
PARAMETER_MAPPING_TYPE = "application/x-ssp-parameter-mapping"


def _read_mapping(pm: etree._Element, ctx: _Reading) -> dict[str, _MappingEntry]:
    """An ``ssd:ParameterMapping`` (an ``.ssm`` file or inline ``ssm:ParameterMapping``):
    ``{source name: (target name, transformation, where)}``."""
    where, line = ctx.where, pm.sourceline
    if pm.get("type", PARAMETER_MAPPING_TYPE) != PARAMETER_MAPPING_TYPE:
        raise SystemStructureError(f"{where} line {line}: parameter mapping of type {pm.get('type')} is not supported")
    if pm.get("sourceBase", "SSD") != "SSD":
        raise SystemStructureError(f"{where} line {line}: parameter mapping with sourceBase={pm.get('sourceBase')!r} "
                                   "(a file inside the component) is not supported")
    if pm.get("source"):
        path = _source_path(ctx.base, str(pm.get("source")), ctx.confine, f"{where} line {line}: parameter mapping")
        if not path.exists():
            raise SystemStructureError(f"{where} line {line}: parameter mapping {path.name} does not exist")
        m, mwhere = _parse_xml(path), path.name
        version = _read_version(m, mwhere)
    else:
        m, mwhere = pm.find(_q(SSM, "ParameterMapping")), where
        if m is None:
            raise SystemStructureError(f"{where} line {line}: ParameterMapping has no source and no "
                                       "ssm:ParameterMapping")
        m = etree.fromstring(etree.tostring(m))  # validated as a document of its own
        version = ctx.version
    _validate_read(m, "SystemStructureParameterMapping.xsd", mwhere, version)
    entries: dict[str, _MappingEntry] = {}
    for e in m.findall(_q(SSM, "MappingEntry")):
        transforms = [c for c in e if isinstance(c.tag, str) and etree.QName(c).namespace == SSC]
        entries[str(e.get("source"))] = (str(e.get("target")), transforms[0] if transforms else None, mwhere)
    return entries


def _xml_bool(text: str | None, where: str) -> bool:
    if text in ("true", "1"):
        return True
    if text in ("false", "0"):
        return False
    raise SystemStructureError(f"{where}: {text!r} is not a Boolean")


def _transform(value: float | str, t: etree._Element, name: str, where: str) -> float | str:
    """``value`` through a mapping entry's transformation (SSP 1.0 §5.3.2: linear, or a
    Boolean, Integer or Enumeration map; a value a map does not list is an error)."""
    at = f"{where} line {t.sourceline}: mapping of {name}"
    kind = _local(t)
    if kind == "LinearTransformation":
        if isinstance(value, str):
            raise SystemStructureError(f"{at}: a linear transformation needs a number, got {value!r}")
        return _num(t, "factor", where, "1") * value + _num(t, "offset", where, "0")
    pairs = [(me.get("source"), me.get("target")) for me in t.findall(_q(SSC, "MapEntry"))]
    out: float | str | None
    try:
        if kind == "BooleanMappingTransformation":
            booleans = {_xml_bool(a, at): _xml_bool(b, at) for a, b in pairs}
            hit = booleans.get(value not in (0, 0.0, "false"))
            out = None if hit is None else float(hit)
        elif kind == "IntegerMappingTransformation":
            integers = {int(str(a)): int(str(b)) for a, b in pairs}
            found = integers.get(value if isinstance(value, int) else int(float(value)))
            out = found
        elif kind == "EnumerationMappingTransformation":
            out = {str(a): str(b) for a, b in pairs}.get(value if isinstance(value, str) else str(int(value)))
        else:
            raise SystemStructureError(f"{at}: transformation <{kind}> is not supported")
    except (TypeError, ValueError):
        raise SystemStructureError(f"{at}: value {value!r} does not fit a {kind}") from None
    if out is None:
        raise SystemStructureError(f"{at}: value {value!r} has no MapEntry in its {kind}")
    return out


def _map_values(values: dict[str, float | str], entries: dict[str, _MappingEntry]) -> dict[str, float | str]:
    """Parameter values renamed and transformed by a mapping (names it does not list stay)."""
    out: dict[str, float | str] = {}
    for name, value in values.items():
        if name in entries:
            target, transform, mwhere = entries[name]
            out[target] = value if transform is None else _transform(value, transform, name, mwhere)
        else:
            out[name] = value
    return out


def _integer(raw: str | None) -> int:
    """An integer attribute exactly (``9007199254740993`` stays itself; ``"3.0"`` is 3)."""
    text = str(raw).strip()
    try:
        return int(text)
    except ValueError:
        number = float(text)
        if not number.is_integer():
            raise
        return int(number)


def _parameter_values(pset: etree._Element, where: str) -> dict[str, float | str]:
    out = {}
    for p in pset.iter(_q(SSV, "Parameter")):
        name = p.get("name")
        typed = [c for c in p if isinstance(c.tag, str) and c.tag.startswith(f"{{{SSV}}}")]
        if not typed:
            raise SystemStructureError(f"{where} line {p.sourceline}: parameter {name} has no value")
        t = typed[0]
        kind = _local(t)
        if kind not in ("Real", "Integer", "Boolean", "String", "Enumeration"):
            raise SystemStructureError(
                f"{where} line {t.sourceline}: parameter {name} of type {kind} is not supported"
            )
        raw = t.get("value")
        try:
            if kind == "String":
                value = str(raw) if raw is not None else ""
            elif kind == "Boolean":
                if raw not in ("true", "false", "1", "0"):
                    raise ValueError(raw)
                value = float(raw in ("true", "1"))
            elif kind == "Enumeration":  # an item's name (SSP) or its value
                value = int(raw) if raw is not None and raw.lstrip("-").isdigit() else str(raw)
            elif kind == "Integer":  # a Python int: exact at any width (Int64, UInt64 of SSP 2.0)
                value = _integer(raw)
            else:
                value = float(raw)
        except (TypeError, ValueError):
            raise SystemStructureError(
                f"{where} line {t.sourceline}: parameter {name} has value {raw!r}"
            ) from None
        out[str(name)] = value
    return out


def _units(root: etree._Element, where: str) -> dict[str, tuple[dict[str, int], float, float]]:
    out = {}
    ue = root.find(_q(SSD, "Units"))
    if ue is None:
        return out
    keys = _BASE_KEYS
    for u in ue.findall(_q(SSC, "Unit")):
        b = u.find(_q(SSC, "BaseUnit"))
        if b is None:
            raise SystemStructureError(f"{where} line {u.sourceline}: unit {u.get('name')} has no BaseUnit")
        exps = {k: _num(b, k, where, "0", int) for k in keys if _num(b, k, where, "0", int)}
        factor = _num(b, "factor", where, "1")
        if not (math.isfinite(factor) and factor != 0):  # SI value = factor * value + offset: no inverse
            raise SystemStructureError(f"{where} line {b.sourceline}: unit {u.get('name')} has BaseUnit factor "
                                       f"{factor!r} (must be finite and non-zero)")
        out[str(u.get("name"))] = (exps, factor, _num(b, "offset", where, "0"))
    return out


def _source_path(base: Path, source: str, confine: Path | None, where: str) -> Path:
    """The file a ``source`` attribute names, resolved from ``base``; inside ``confine``
    (the extracted archive) when given, else an error naming the value."""
    p = Path(source)
    resolved = p if p.is_absolute() else (base / p).resolve()
    if confine is not None:
        root = confine.resolve()
        if p.is_absolute() or (resolved != root and root not in resolved.parents):
            raise SystemStructureError(
                f"{where}: source {source!r} lies outside the archive (sources must be relative paths inside it)"
            )
    return resolved


def read_ssd(path: Path, base_dir: Path | None = None, data: bytes | None = None,
             confine: Path | None = None) -> SystemStructure:
    """Read a ``SystemStructure.ssd`` (written by this project or another tool).

    Parameters
    ----------
    path : Path
        The ``.ssd`` file (component sources and ``.ssv`` files resolve relative to it).
    base_dir : Path, optional
        Folder to resolve relative paths against (default: the file's folder).
    confine : Path, optional
        Component and parameter sources must lie inside this folder (an extracted
        ``.ssp``): absolute paths and ``..`` leading out of it are errors.

    Raises
    ------
    SystemStructureError
        Malformed XML, schema violations, unsupported elements (with their line),
        unknown connectors, mismatched types or units without a conversion.
    """
    where = path.name
    root = _parse_xml(path, data)
    if _local(root) != "SystemStructureDescription" or etree.QName(root).namespace != SSD:
        raise SystemStructureError(f"{where}: root element is not ssd:SystemStructureDescription")
    version = _read_version(root, where)
    _validate_read(root, "SystemStructureDescription.xsd", where, version)
    sysel = root.find(_q(SSD, "System"))
    assert sysel is not None  # the schema requires it
    _check_children(root, _SUPPORTED_ROOT_CHILDREN, where)
    _check_children(sysel, _SUPPORTED_SYSTEM_CHILDREN, where)
    _note_annotations(root, where)
    _note_annotations(root.find(_q(SSD, "DefaultExperiment")), where)
    ex = _default_experiment(root, where)
    extras = ex.extras
    ctx = _Reading(where, base_dir or path.parent, confine, _units(root, where), ex.step, version)
    tree = _Tree()
    _read_system(sysel, (), ctx, tree)
    components, connections = _flatten(tree, ctx)
    name = str(extras.get("name") or root.get("name") or sysel.get("name"))
    if not components:
        raise SystemStructureError(f"{where}: system {name!r} has no components (nothing to simulate)")
    _study_decimations(components, extras, where)
    metrics, plots, record, record_decimation = _study(extras, where)
    system = SystemStructure(
        name=name,
        description=str(extras.get("description") or sysel.get("description") or ""),
        components=components,
        connections=connections,
        start_time=ex.start,
        stop_time=ex.stop if ex.stop is not None else ex.start + 1.0,
        step_size=ex.step if ex.step is not None else 0.0,
        study=Study(algorithm=ex.algorithm, record=record, record_decimation=record_decimation, metrics=metrics,
                    plots=plots),
        source=path,
    )
    system.validate()
    return system


#: a component's connector: (kind, type, unit)
_ConnectorInfo = tuple[str, str, "str | None"]


@dataclass(frozen=True)
class _Reading:
    """What the parts of one SSD's reading share."""

    where: str  # the file name, for messages
    base: Path  # folder relative sources resolve from
    confine: Path | None  # sources must stay inside (an extracted archive)
    units: dict[str, tuple[dict[str, int], float, float]]
    step: float | None  # the base step, for step size hints
    version: str = "1.0"  # the SSD's SSP version (inline parameter sets and mappings share it)


#: purely graphical SSD elements (positions, icons, routing): they do not change the system
_GRAPHICAL = {"SystemGeometry", "ElementGeometry", "ConnectorGeometry", "ConnectionGeometry", "GraphicalElements"}


def _children(el: etree._Element | None) -> list[etree._Element]:
    """The element children of ``el``, without comments, processing instructions and the
    purely graphical elements other tools write (geometry, notes)."""
    return [c for c in (el if el is not None else [])
            if isinstance(c.tag, str) and etree.QName(c).localname not in _GRAPHICAL]


def _check_children(el: etree._Element, supported: set[str], where: str) -> None:
    for child in _children(el):
        if _local(child) not in supported:
            raise _unsupported(child, where)


@dataclass
class _Experiment:
    """What ``DefaultExperiment`` and the algorithm annotations of an SSD say."""

    start: float = 0.0
    stop: float | None = None
    step: float | None = None  # the base step (OSP's, else OMSimulator's fixed-step master)
    algorithm: str = "jacobi"
    extras: dict[str, Any] = field(default_factory=dict)  # the project's study annotation


def _default_experiment(root: etree._Element, where: str) -> _Experiment:
    """The default experiment (start, stop), the base step and the study annotation.

    The base step is OSP's ``osp:FixedStepAlgorithm baseStepSize`` (libcosim), else the
    ``stepSize`` of OMSimulator's ``oms:FixedStepMaster`` on the top-level system.
    """
    ex = _Experiment()
    de = root.find(_q(SSD, "DefaultExperiment"))
    if de is not None:
        ex.stop = _num(de, "stopTime", where) if de.get("stopTime") is not None else None
        ex.start = _num(de, "startTime", where) if de.get("startTime") is not None else 0.0
        for a in de.iter(_q(SSC, "Annotation")):
            if a.get("type") == "com.opensimulationplatform":
                fs = a.find(f"{{{OSP}}}Algorithm/{{{OSP}}}FixedStepAlgorithm")
                if fs is not None:
                    ex.step = _num(fs, "baseStepSize", where)
            elif a.get("type") in ("org.fuzzycosim.study", "org.fuzzycosim.scenario"):
                sc = a.find(_q(FCS, "Study"))
                if sc is None:
                    sc = a.find(_q(FCS_OLD, "Scenario"))
                if sc is not None:
                    ex.algorithm = sc.get("algorithm", "gauss-seidel")
                    ex.extras = _study_json(sc, where)
    if ex.step is None:
        ex.step = _oms_step(root.find(_q(SSD, "System")), where)
    return ex


def _oms_step(sysel: etree._Element | None, where: str) -> float | None:
    """``stepSize`` of OMSimulator's fixed-step master annotation on a system, if any."""
    anns = sysel.find(_q(SSD, "Annotations")) if sysel is not None else None
    for a in anns.findall(_q(SSC, "Annotation")) if anns is not None else []:
        if a.get("type") != "org.openmodelica":
            continue
        for fs in a.iter(f"{{{OMS}}}FixedStepMaster"):
            if fs.get("stepSize") is not None:
                return float(_num(fs, "stepSize", where))
    return None


def _study_json(sc: etree._Element, where: str) -> dict[str, Any]:
    try:
        extras = json.loads(sc.text or "{}")
        if not isinstance(extras, dict):
            raise ValueError("not an object")
    except (ValueError, RecursionError):
        raise SystemStructureError(f"{where} line {sc.sourceline}: study annotation is not JSON") from None
    return extras


def _read_component(el: etree._Element, ctx: _Reading) -> tuple[Component, dict[str, _ConnectorInfo]]:
    """One ``ssd:Component``: its FMU, connectors, parameter values and decimation."""
    where = ctx.where
    if _local(el) != "Component":
        raise _unsupported(el, where)
    name = str(el.get("name"))
    ctype = el.get("type", FMU_TYPE)
    if ctype != FMU_TYPE:
        raise SystemStructureError(f"{where} line {el.sourceline}: component {name} of type {ctype} is not supported")
    at = f"{where} line {el.sourceline}: component {name}"
    src_path = _source_path(ctx.base, _local_path(str(el.get("source")), at), ctx.confine, at)
    params: dict[str, float] = {}
    decimation = 1
    conn_map: dict[str, _ConnectorInfo] = {}
    for child in _children(el):
        tag = _local(child)
        if tag == "Connectors":
            conn_map.update(_read_connectors(child, f"component {name}", where))
        elif tag == "ParameterBindings":
            params.update(_read_bindings(child, ctx))
        elif tag == "Annotations":
            decimation = _decimation(child, name, ctx) or decimation
            _note_annotations(el, where)
        else:
            raise _unsupported(child, where)
    return Component(name, str(src_path), params, decimation), conn_map


def _read_connectors(el: etree._Element, component: str, where: str) -> dict[str, _ConnectorInfo]:
    """The connectors of a component (``component NAME``) or a system (``system NAME``)."""
    out: dict[str, _ConnectorInfo] = {}
    for c in el.findall(_q(SSD, "Connector")):
        typed = [t for t in c if isinstance(t.tag, str) and etree.QName(t).namespace == SSC]
        ctype = _local(typed[0]) if typed else "Real"
        unit = typed[0].get("unit") if typed else None
        cname = str(c.get("name"))
        if cname in out:
            raise SystemStructureError(f"{where} line {c.sourceline}: {component}: duplicate connector {cname!r}")
        out[cname] = (str(c.get("kind")), ctype, unit)
    return out


def _read_bindings(el: etree._Element, ctx: _Reading) -> dict[str, float | str]:
    """The values of ``ssd:ParameterBindings``, in order (a later binding wins): each from
    an ``.ssv`` source or inline ``ssd:ParameterValues``, with its ``prefix`` prepended and
    then its ``ssd:ParameterMapping`` applied."""
    where = ctx.where
    params: dict[str, float | str] = {}
    for pb in el.findall(_q(SSD, "ParameterBinding")):
        line = pb.sourceline
        if pb.get("type", PARAMETER_SET_TYPE) != PARAMETER_SET_TYPE:
            raise SystemStructureError(f"{where} line {line}: parameter binding of type {pb.get('type')} "
                                       "is not supported")
        if pb.get("sourceBase", "SSD") != "SSD":
            raise SystemStructureError(f"{where} line {line}: parameter binding with sourceBase="
                                       f"{pb.get('sourceBase')!r} (a file inside the component) is not supported")
        if pb.get("source"):
            ssv = _source_path(ctx.base, str(pb.get("source")), ctx.confine,
                               f"{where} line {line}: parameter binding")
            values = _read_ssv(ssv, f"{where} line {line}")
        else:
            pv = pb.find(_q(SSD, "ParameterValues"))
            if pv is None:
                raise SystemStructureError(f"{where} line {line}: ParameterBinding has no source and no values")
            values = _parameter_values(pv, where)
        prefix = pb.get("prefix") or ""
        if prefix:
            values = {prefix + k: v for k, v in values.items()}
        mapping = pb.find(_q(SSD, "ParameterMapping"))
        if mapping is not None:
            values = _map_values(values, _read_mapping(mapping, ctx))
        params.update(values)
    return params


def _decimation(el: etree._Element, component: str, ctx: _Reading) -> int | None:
    """The decimation an OSP step size hint asks for (None without a hint or base step)."""
    decimation = None
    for a in el.iter(_q(SSC, "Annotation")):
        if a.get("type") != "com.opensimulationplatform":
            continue
        hint = a.find(_q(OSP, "StepSizeHint"))
        if hint is None or not ctx.step:
            continue
        ratio = _num(hint, "value", ctx.where) / ctx.step
        decimation = max(1, round(ratio))
        if abs(ratio - decimation) > 1e-9 * max(1.0, ratio):
            raise SystemStructureError(
                f"{ctx.where} line {hint.sourceline}: step size hint of {component} is not a multiple of the base step"
            )
    return decimation


#: an endpoint in the system tree: (element path from the root system, connector name)
_End = tuple[tuple[str, ...], str]


@dataclass
class _Link:
    """One ``ssd:Connection`` of some level of the tree."""

    start: _End
    end: _End
    factor: float
    offset: float
    explicit: bool
    line: int


@dataclass
class _Tree:
    """What the levels of a system tree hold, by element path."""

    components: dict[tuple[str, ...], Component] = field(default_factory=dict)
    connectors: dict[tuple[str, ...], dict[str, _ConnectorInfo]] = field(default_factory=dict)
    systems: set[tuple[str, ...]] = field(default_factory=set)
    links: list[_Link] = field(default_factory=list)
    bindings: dict[tuple[str, ...], dict[str, float | str]] = field(default_factory=dict)


#: the separator of flattened instance names of nested systems (``sub/plant``): not a dot,
#: which separates the instance from the variable in ``instance.variable``
NESTED = "/"


def _read_system(sysel: etree._Element, path: tuple[str, ...], ctx: _Reading, tree: _Tree) -> None:
    """Read one ``ssd:System`` level into ``tree`` (components, subsystems, connectors,
    connections and system-level parameter bindings), recursively."""
    where = ctx.where
    _check_children(sysel, _SUPPORTED_SYSTEM_CHILDREN, where)
    _note_annotations(sysel, where)
    tree.systems.add(path)
    tree.connectors[path] = _read_connectors(sysel.find(_q(SSD, "Connectors")), f"system {'/'.join(path) or 'root'}",
                                             where) if sysel.find(_q(SSD, "Connectors")) is not None else {}
    pbs = sysel.find(_q(SSD, "ParameterBindings"))
    if pbs is not None:
        tree.bindings[path] = _read_bindings(pbs, ctx)
    for el in _children(sysel.find(_q(SSD, "Elements"))):
        name = str(el.get("name"))
        if NESTED in name or "." in name:
            raise SystemStructureError(f"{where} line {el.sourceline}: element name {name!r} contains "
                                       f"{NESTED!r} or '.'")
        sub = (*path, name)
        if sub in tree.components or sub in tree.systems:
            raise SystemStructureError(f"{where} line {el.sourceline}: duplicate component name {name!r}")
        if _local(el) == "System":
            _read_system(el, sub, ctx, tree)
            continue
        comp, conn_map = _read_component(el, ctx)
        tree.components[sub] = comp
        tree.connectors[sub] = conn_map
    for c in _children(sysel.find(_q(SSD, "Connections"))):
        tree.links.append(_read_link(c, path, tree, ctx))


def _read_link(c: etree._Element, path: tuple[str, ...], tree: _Tree, ctx: _Reading) -> _Link:
    """One ``ssd:Connection`` of the system at ``path``: endpoints checked (an element of
    this system, or the system's own connector when the element is omitted)."""
    where, line = ctx.where, c.sourceline
    ends = []
    for el_key, c_key in (("startElement", "startConnector"), ("endElement", "endConnector")):
        el_name, cname = c.get(el_key), str(c.get(c_key))
        node = (*path, el_name) if el_name else path
        if el_name and node not in tree.components and node not in tree.systems:
            raise SystemStructureError(f"{where} line {line}: connection names unknown component {el_name!r}")
        declared = tree.connectors.get(node, {})
        if (declared or node in tree.systems) and cname not in declared:
            what = f"component {el_name}" if node in tree.components else f"system {'/'.join(node) or 'root'}"
            raise SystemStructureError(f"{where} line {line}: {what} has no connector {cname!r}")
        ends.append((node, cname))
    roles = [_role(node, cname, path, tree) for node, cname in ends]
    if (roles[0] == "sink" or roles[1] == "source") and "source" not in roles[:1] and "sink" not in roles[1:]:
        # written end to start (the kinds say which end feeds the other): read as it flows
        logger.debug("%s line %s: connection written from its target to its source; read the other way",
                     where, line)
        ends.reverse()
    # suppressUnitConversion: the value passes as it is, whatever the connectors' units
    factor, offset, explicit = 1.0, 0.0, c.get("suppressUnitConversion") in ("true", "1")
    for t in _children(c):
        if _local(t) != "LinearTransformation":
            raise _unsupported(t, where)
        factor = _num(t, "factor", where, "1")
        offset = _num(t, "offset", where, "0")
        explicit = True
    return _Link(ends[0], ends[1], factor, offset, explicit, line)


def _role(node: tuple[str, ...], cname: str, level: tuple[str, ...], tree: _Tree) -> str | None:
    """Whether a connection end at ``level`` feeds (``source``) or is fed (``sink``), from its
    connector's kind: a component's output feeds; a system's own input feeds the inside of
    that system, a subsystem's input is fed from outside it (None: kind unknown or inout)."""
    info = tree.connectors.get(node, {}).get(cname)
    kind = info[0] if info else None
    if kind not in ("input", "parameter", "output", "calculatedParameter"):
        return None
    inward = kind in ("input", "parameter")
    if node in tree.components or node != level:  # a component, or a subsystem seen from outside
        return "sink" if inward else "source"
    return "source" if inward else "sink"  # the system's own connector, seen from inside


def _flatten(tree: _Tree, ctx: _Reading) -> tuple[dict[str, Component], list[Connection]]:
    """Components with flattened names (``sub/plant``) and the connections between them,
    followed through system connectors; system-level parameter bindings applied."""
    where = ctx.where
    names = {p: NESTED.join(p) for p in tree.components}
    components = {}
    for p, comp in tree.components.items():
        components[names[p]] = Component(names[p], comp.fmu, dict(comp.parameters), comp.decimation, strict=False)
    # a system's bindings take precedence over those of its subsystems and components
    # (SSP 1.0, ParameterBinding): applied deepest first, each level overriding the one below
    feeds: dict[_End, list[_End]] = {}
    for link in tree.links:
        feeds.setdefault(link.start, []).append(link.end)
    for sys_path in sorted(tree.bindings, key=len, reverse=True):
        ignored = []
        for ref, value in tree.bindings[sys_path].items():
            targets = _binding_targets(tree, feeds, sys_path, ref)
            if not targets:
                ignored.append(ref)
            for comp_path, var in targets:
                components[names[comp_path]].parameters[var] = value
        if ignored:  # SSP: names that match no variable are ignored
            logger.warning("%s: %d parameter binding(s) of system %s name no variable and are ignored: %s", where,
                           len(ignored), NESTED.join(sys_path) or "root", ", ".join(ignored[:5]) +
                           (", ..." if len(ignored) > 5 else ""))
    incoming: dict[_End, _Link] = {}
    for link in tree.links:
        if link.end in incoming:
            raise SystemStructureError(f"{where} line {link.line}: {'/'.join(link.end[0])}.{link.end[1]} has two "
                                       "incoming connections")
        incoming[link.end] = link
    connections = []
    for end, link in incoming.items():
        if end[0] not in tree.components:
            continue  # into a system connector: followed from the component input it feeds
        factor, offset, explicit, start, seen = link.factor, link.offset, link.explicit, link.start, {end}
        while start[0] not in tree.components:  # a system's connector: follow what feeds it
            upstream = incoming.get(start)
            if upstream is None or start in seen:
                start = None
                break
            seen.add(start)
            factor, offset = factor * upstream.factor, factor * upstream.offset + offset
            explicit = explicit or upstream.explicit
            start = upstream.start
        if start is None:
            logger.debug("%s: %s.%s is fed by an unconnected system input; it keeps its start value",
                         where, names[end[0]], end[1])
            continue
        connections.append(_connection(start, end, factor, offset, explicit, names, tree, ctx, link.line))
    return components, connections


def _binding_targets(tree: _Tree, feeds: dict[_End, list[_End]], system: tuple[str, ...],
                     ref: str) -> list[_End]:
    """The component variables a system-level parameter name binds: a hierarchical name
    (``sub.plant.k``: elements then the variable, which may itself contain dots; ``sub/plant.k``
    is read the same), or a connector of the system (every component input it feeds)."""
    head, dot, tail = ref.partition(".")
    if NESTED in head:
        ref = head.replace(NESTED, ".") + dot + tail
    node, rest = system, ref
    while True:
        head, dot, tail = rest.partition(".")
        child = (*node, head)
        if dot and child in tree.systems:
            node, rest = child, tail
        elif dot and child in tree.components:
            return [(child, tail)]
        else:
            break
    if rest not in tree.connectors.get(node, {}):
        return []
    out, todo, seen = [], [(node, rest)], set()
    while todo:  # follow the system connector to what it feeds
        end = todo.pop()
        for nxt in feeds.get(end, []):
            if nxt in seen:
                continue
            seen.add(nxt)
            (out if nxt[0] in tree.components else todo).append(nxt)
    return out


def _connection(start: _End, end: _End, factor: float, offset: float, explicit: bool,
                names: dict[tuple[str, ...], str], tree: _Tree, ctx: _Reading, line: int) -> Connection:
    """The connection between two component connectors: types matched, units converted."""
    where = ctx.where
    s_name, e_name = f"{names[start[0]]}.{start[1]}", f"{names[end[0]]}.{end[1]}"
    s_info = tree.connectors[start[0]].get(start[1])
    e_info = tree.connectors[end[0]].get(end[1])
    if s_info and e_info:
        if s_info[1] != e_info[1] and not (s_info[1] in ("Integer", "Enumeration") and e_info[1] == "Real"):
            raise SystemStructureError(
                f"{where} line {line}: connection {s_name} ({s_info[1]}) -> {e_name} ({e_info[1]}): mismatched types"
            )
        su, eu = s_info[2], e_info[2]
        if su and eu and su != eu and not explicit:
            factor, offset = _unit_conversion(su, eu, ctx.units, f"{where} line {line}")
    return Connection(s_name, e_name, factor, offset, explicit)


def _study(extras: dict[str, Any], where: str) -> tuple[list[MetricSpec], list[PlotSpec], list[str], int]:
    """Metrics, plots, recording and decimation of the study annotation."""
    try:
        metrics = [MetricSpec(**m) for m in extras.get("metrics", [])]
        plots = [PlotSpec(**p) for p in extras.get("plots", [])]
        record = [str(r) for r in extras.get("record", ["*"])]
        record_decimation = int(extras.get("record_decimation", 1))
    except (TypeError, ValueError, AttributeError) as exc:
        raise SystemStructureError(f"{where}: invalid org.fuzzycosim.study annotation ({exc})") from None
    return metrics, plots, record, record_decimation


def _unit_conversion(
    src: str, dst: str, units: dict[str, tuple[dict[str, int], float, float]], where: str
) -> tuple[float, float]:
    """factor, offset with ``dst_value = factor * src_value + offset`` (SSP 1.0 §5.3.2)."""
    if src not in units or dst not in units:
        missing = [u for u in (src, dst) if u not in units]
        raise SystemStructureError(f"{where}: units {missing} are not defined in ssd:Units; no conversion")
    (es, fs, os_), (ed, fd, od) = units[src], units[dst]
    # the radian is dimensionless in the SI: rad/s and 1/s are compatible with factor 1
    es = {k: v for k, v in es.items() if k != "rad"}
    ed = {k: v for k, v in ed.items() if k != "rad"}
    if es != ed:
        raise SystemStructureError(
            f"{where}: units {src!r} and {dst!r} have different dimensions and no conversion"
        )
    # SI value = factor * value + offset for each unit
    return fs / fd, (os_ - od) / fd


def read_ssp(path: Path, workdir: Path) -> SystemStructure:
    """Extract an ``.ssp`` safely into ``workdir`` and read its ``SystemStructure.ssd``."""
    target = safe_extract(path, workdir)
    ssd = target / "SystemStructure.ssd"
    if not ssd.exists():
        raise SystemStructureError(f"{path}: no SystemStructure.ssd in the archive")
    system = read_ssd(ssd, confine=target)
    system.source = path
    return system
