"""System structure: components, connections, parameter sets and scenario metadata.

A system is a YAML file under ``systems/``. Its vocabulary is the one of SSP 1.0
(``SystemStructure.ssd``) so that it maps one to one onto ``.ssd``/``.ssv`` files:

==================  =====================================================
YAML                SSP 1.0
==================  =====================================================
``components``      ``ssd:Elements/ssd:Component`` (``source`` = the FMU)
``parameters``      ``ssd:ParameterBindings`` with an ``.ssv`` parameter set
``connections``     ``ssd:Connections/ssd:Connection``
``factor/offset``   ``ssc:LinearTransformation``
``stop_time`` ...   ``ssd:DefaultExperiment`` and the run's annotations
==================  =====================================================

Numbers may be written as expressions of ``pi`` (``pi/30``), evaluated safely.
"""

from __future__ import annotations

import ast
import difflib
import json
import math
import operator
import re
from collections import Counter
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from .errors import SystemStructureError
from .safeio import read_limited

__all__ = [
    "Study",
    "did_you_mean",
    "systems_dir",
    "safe_name",
    "load_yaml_system",
    "check_keys",
    "load_yaml",
    "Component",
    "Connection",
    "MetricSpec",
    "PlotSpec",
    "SystemStructure",
    "evaluate_number",
    "parse_metrics",
    "split_variable",
    "whole_number",
]

_BINOPS = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
    ast.Pow: operator.pow,
}
_NAMES = {"pi": math.pi, "e": math.e, "inf": math.inf, "nan": math.nan}
_FUNCS = {"sqrt": math.sqrt, "sin": math.sin, "cos": math.cos, "exp": math.exp}


def evaluate_number(value: Any, where: str) -> float:
    """Evaluate a number or a small arithmetic expression of ``pi``.

    Parameters
    ----------
    value : float, int or str
        ``0.1``, ``"pi/30"``, ``"2*pi"``, ``"sqrt(2)/2"``.
    where : str
        Context for the error message.

    Raises
    ------
    SystemStructureError
        If the value is not a number or an allowed expression.
    """
    if isinstance(value, bool):
        return float(value)
    if isinstance(value, (int, float)):
        try:
            return float(value)
        except OverflowError:  # an integer beyond the float range
            raise SystemStructureError(f"{where}: {str(value)[:20]}... ({len(str(value))} digits) is too large "
                                       "a number") from None
    if not isinstance(value, str):
        raise SystemStructureError(f"{where}: expected a number, got {value!r}")

    def ev(node: ast.AST) -> float:
        if isinstance(node, ast.Expression):
            return ev(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)):
            return float(node.value)
        if isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
            return _BINOPS[type(node.op)](ev(node.left), ev(node.right))
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            v = ev(node.operand)
            return -v if isinstance(node.op, ast.USub) else v
        if isinstance(node, ast.Name) and node.id in _NAMES:
            return _NAMES[node.id]
        if (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Name)
            and node.func.id in _FUNCS
            and len(node.args) == 1
        ):
            return _FUNCS[node.func.id](ev(node.args[0]))
        raise ValueError(ast.dump(node))

    try:
        return float(ev(ast.parse(value.strip(), mode="eval")))
    except OverflowError:
        raise SystemStructureError(f"{where}: {value!r} is too large a number") from None
    except ZeroDivisionError:
        raise SystemStructureError(f"{where}: {value!r} divides by zero") from None
    except (SyntaxError, ValueError):
        raise SystemStructureError(
            f"{where}: {value!r} is not a number (expected e.g. 0.5, 1e-3, pi/30 or sqrt(2)/2; names allowed: "
            f"{', '.join(_NAMES)}, functions: {', '.join(_FUNCS)})") from None


def split_variable(ref: str, where: str) -> tuple[str, str]:
    """Split ``"instance.variable"`` (the variable may contain dots and brackets)."""
    inst, dot, var = ref.partition(".")
    if not dot or not inst or not var:
        raise SystemStructureError(f"{where}: {ref!r} is not of the form instance.variable")
    return inst, var


@dataclass
class Component:
    """One FMU instance.

    Attributes
    ----------
    name : str
        Instance name.
    fmu : str
        FMU name (resolved in the FMU folder) or a path to an ``.fmu`` file.
    parameters : dict
        Start values of parameters (and inputs), by FMI variable name.
    decimation : int
        The component steps every ``decimation`` base steps.
    strict : bool
        A parameter name the FMU does not have is an error (system files of this project);
        False: it is ignored with a warning, as SSP specifies for parameter bindings.
    """

    name: str
    fmu: str
    parameters: dict[str, float] = field(default_factory=dict)
    decimation: int = 1
    strict: bool = True


@dataclass
class Connection:
    """``source -> target`` with the linear transformation ``target = factor*source + offset``."""

    source: str
    target: str
    factor: float = 1.0
    offset: float = 0.0
    explicit: bool = False  # an explicit LinearTransformation (replaces unit conversion)

    @property
    def source_instance(self) -> str:
        return self.source.partition(".")[0]

    @property
    def source_variable(self) -> str:
        return self.source.partition(".")[2]

    @property
    def target_instance(self) -> str:
        return self.target.partition(".")[0]

    @property
    def target_variable(self) -> str:
        return self.target.partition(".")[2]


@dataclass
class MetricSpec:
    """A scalar the user judges a run by, computed from the recorded signals.

    ``kind`` is ``rms`` (root mean square over ``[start, end]``), ``max_abs``,
    ``final_abs`` (absolute value at the last sample), ``min``/``max``, ``std`` (standard
    deviation over the window), or ``settle``
    (the time from which ``|v| < threshold`` holds to the end of the window).
    """

    name: str
    kind: str
    variable: str
    start: float | None = None
    end: float | None = None
    unit: str = ""
    description: str = ""
    threshold: float | None = None


@dataclass
class PlotSpec:
    """A figure: panels of recorded variables, or a comparison with another system."""

    file: str
    title: str
    panels: list[dict[str, Any]]
    compare_with: str | None = None

    def __post_init__(self) -> None:
        # a file name from a system file is written into the run folder: nothing path-like
        f = str(self.file)
        if not f or f in (".", "..") or "/" in f or "\\" in f or ":" in f or f.startswith("."):
            raise SystemStructureError(f"plot file {f!r} must be a plain file name (it is written into the run folder)")


@dataclass
class Study:
    """What a study does with a system, beyond what SSP holds: the master algorithm, what
    is recorded, the metrics, the figures and the gain-design recipe.

    Written into an ``.ssp`` as the ``org.fuzzycosim.study`` annotation (other tools
    ignore it), read back from it or from a system file's top-level keys.
    """

    algorithm: str = "gauss-seidel"
    record: list[str] = field(default_factory=lambda: ["*"])
    record_decimation: int = 1
    metrics: list[MetricSpec] = field(default_factory=list)
    plots: list[PlotSpec] = field(default_factory=list)
    design: dict[str, Any] | None = None


@dataclass
class SystemStructure:
    """A co-simulation system as SSP 1.0 holds it (components with their FMUs and parameter
    sets, connections with their linear transformations, the default experiment), and the
    :class:`Study` run on it.

    Attributes
    ----------
    stop_time, step_size : float
        The default experiment, s (``step_size`` 0.0: the file names no base step).
    start_time : float
        Start of the default experiment, s (``ssd:DefaultExperiment startTime``; 0.0 by default).
    study : Study
        Algorithm, recording, metrics, figures, design recipe.
    source : Path, optional
        The file it was read from (relative FMU paths resolve from its folder).
    """

    name: str
    description: str
    components: dict[str, Component]
    connections: list[Connection]
    stop_time: float
    step_size: float
    study: Study = field(default_factory=Study)
    start_time: float = 0.0
    source: Path | None = None

    @property
    def algorithm(self) -> str:
        """The study's master algorithm (``"gauss-seidel"`` or ``"jacobi"``)."""
        return self.study.algorithm

    def resolve_fmu(self, fmu: str, fmu_dir: Path) -> Path:
        """Where a component's FMU is: ``<fmu_dir>/<Name>.fmu`` for a name, or a ``.fmu`` path
        (relative to the folder of the file that names it).

        Raises
        ------
        SystemStructureError
            For a source that is a URI other than ``file:`` (``proxyfmu://`` of libcosim,
            ``http://``): only local FMU files can be loaded.
        """
        p = Path(_local_path(fmu, f"system {self.name}"))
        if p.suffix == ".fmu":
            if not p.is_absolute() and self.source is not None:
                p = Path(self.source).parent / p
            return p
        return Path(fmu_dir) / f"{fmu}.fmu"

    def validate(self) -> None:
        """Check names and references that do not need the FMUs."""
        for c in self.connections:
            for ref, inst in ((c.source, c.source_instance), (c.target, c.target_instance)):
                if inst not in self.components:
                    raise SystemStructureError(
                        f"system {self.name}: connection {c.source} -> {c.target} names unknown "
                        f"component {inst!r} (known: {sorted(self.components)})"
                    )
                split_variable(ref, f"system {self.name}")
        counts = Counter(c.target for c in self.connections)
        dup = sorted(t for t, n in counts.items() if n > 1)
        if dup:
            raise SystemStructureError(f"system {self.name}: inputs connected twice: {dup}")
        for comp in self.components.values():
            if comp.decimation < 1:
                raise SystemStructureError(
                    f"system {self.name}: component {comp.name} has decimation "
                    f"{comp.decimation} (must be an integer >= 1)"
                )
        if self.algorithm not in ("gauss-seidel", "jacobi"):
            raise SystemStructureError(
                f"system {self.name}: algorithm {self.algorithm!r} is not gauss-seidel or jacobi"
            )

    def to_dict(self) -> dict[str, Any]:
        """Plain-data form (for ``run.json``)."""
        return {
            "name": self.name,
            "components": {
                n: {"fmu": c.fmu, "parameters": c.parameters, "decimation": c.decimation}
                for n, c in self.components.items()
            },
            "connections": [
                {"from": c.source, "to": c.target, "factor": c.factor, "offset": c.offset}
                for c in self.connections
            ],
            "start_time": self.start_time,
            "stop_time": self.stop_time,
            "step_size": self.step_size,
            "algorithm": self.study.algorithm,
        }


def _parameter_value(value: Any, where: str) -> float | int | bool | str:
    """A parameter of a system file: a number or an expression of ``pi`` (Real, Integer,
    Enumeration), ``true``/``false`` (Boolean), or other text (String). Whether the value
    fits the variable's type is checked against the FMU when it is set. An integer beyond
    the floats' exact range (``|value| > 2**53``: FMI 3.0 Int64, UInt64) stays a Python int."""
    if isinstance(value, bool):
        return value
    text = value.strip() if isinstance(value, str) else None
    if isinstance(value, int) or (text and text.lstrip("+-").isascii() and text.lstrip("+-").isdigit()):
        try:
            exact = int(value)
        except ValueError:  # more digits than int() takes
            raise SystemStructureError(f"{where}: {text[:20]}... is too long a number") from None
        if not -(2**63) <= exact < 2**64:  # beyond every FMI integer type (Int64, UInt64) and a float's range
            raise SystemStructureError(f"{where}: {(text or str(value))[:20]}... is too large a number "
                                       "(no FMI integer type holds it)")
        if abs(exact) > 2**53:
            return exact
    if isinstance(value, str):
        try:
            return evaluate_number(value, where)
        except SystemStructureError:
            if _ARITHMETIC.fullmatch(value) and any(ch.isdigit() for ch in value):
                raise  # meant as a number (9**9**9, 1/0): not a String value
            return value
    return evaluate_number(value, where)


#: text that can only be meant as an arithmetic expression (digits and operators)
_ARITHMETIC = re.compile(r"[0-9.eE+\-*/%()\s]+")


def _local_path(source: str, where: str) -> str:
    """A component source as a local path: ``file:`` URIs decoded; other schemes refused."""
    m = re.match(r"([A-Za-z][A-Za-z0-9+.-]+):", source)
    if m is None or len(m.group(1)) == 1:  # no scheme, or a Windows drive letter
        return source
    if m.group(1).lower() == "file":
        from urllib.parse import unquote, urlparse

        return unquote(urlparse(source).path)
    raise SystemStructureError(
        f"{where}: FMU source {source!r}: {m.group(1)}: sources are not supported (a local .fmu file is needed; "
        "libcosim's proxyfmu:// runs an FMU in a separate process, which this orchestrator does not)"
    )


def safe_name(name: str) -> str:
    """A system name as one plain file or folder name: no separators, no leading dot, so that
    a name from an untrusted file never leads out of the folder it is joined to."""
    cleaned = re.sub(r"[^A-Za-z0-9._-]+", "_", str(name)).lstrip(".")
    return cleaned or "system"


#: keys a system file may hold, per level (anything else is an error with a hint)
SYSTEM_KEYS = ("name", "description", "extends", "components", "connections", "start_time", "stop_time", "step_size",
               "algorithm", "record", "record_decimation", "metrics", "plots", "design")
COMPONENT_KEYS = ("fmu", "parameters", "decimation")
CONNECTION_KEYS = ("from", "to", "factor", "offset")
METRIC_KEYS = ("kind", "variable", "start", "end", "unit", "description", "threshold")
PLOT_KEYS = ("file", "title", "panels", "compare_with")
#: how deep ``extends:`` may chain (a longer chain is taken as a cycle)
MAX_EXTENDS = 8


def check_keys(data: Mapping[str, Any], allowed: Iterable[str], where: str,
               error: type[Exception] = SystemStructureError) -> None:
    """Refuse keys not in ``allowed``, naming the closest allowed one.

    Raises
    ------
    SystemStructureError (or ``error``)
        ``<where>: unknown key 'paramters' (did you mean 'parameters'?)``.
    """
    allowed = tuple(allowed)
    for key in data:
        if key not in allowed:
            close = difflib.get_close_matches(str(key), allowed, n=1, cutoff=0.6)
            hint = f" (did you mean {close[0]!r}?)" if close else f" (known: {', '.join(allowed)})"
            raise error(f"{where}: unknown key {str(key)!r}{hint}")


#: largest system or sweep file read, bytes
MAX_YAML_BYTES = 4_000_000
#: deepest nesting of mappings and lists accepted in a YAML file
MAX_YAML_DEPTH = 50


class _StrictLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` without aliases (a small file cannot expand into gigabytes), without
    duplicate keys (two components of one name would silently keep the last) and with a
    bounded nesting depth."""

    def compose_node(self, parent: Any, index: Any) -> Any:
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            raise yaml.constructor.ConstructorError(None, None, "YAML aliases (*name) are not allowed",
                                                    event.start_mark)
        self._depth = getattr(self, "_depth", 0) + 1
        try:
            if self._depth > MAX_YAML_DEPTH:
                raise yaml.constructor.ConstructorError(None, None, f"nested deeper than {MAX_YAML_DEPTH} levels",
                                                        self.peek_event().start_mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_mapping(self, node: Any, deep: bool = False) -> Any:
        seen: set[Any] = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if isinstance(key, (str, int, float, bool)) and key in seen:
                raise yaml.constructor.ConstructorError(None, None, f"duplicate key {key!r}", key_node.start_mark)
            seen.add(key) if isinstance(key, (str, int, float, bool)) else None
        return super().construct_mapping(node, deep=deep)


def load_yaml(path: Path, where: str | None = None, error: type[Exception] = SystemStructureError) -> Any:
    """Read a YAML file with the project's one loader (safe: no Python tags, no aliases, no
    duplicate keys, bounded size and depth).

    Raises
    ------
    SystemStructureError (or ``error``)
        Unreadable file or invalid YAML, in one line.
    """
    where = where or str(path)
    try:
        text = read_limited(Path(path), MAX_YAML_BYTES, where, error, "a system file").decode("utf-8")
    except UnicodeDecodeError:
        raise error(f"{where}: not UTF-8 text") from None
    try:
        return yaml.load(text, Loader=_StrictLoader)  # noqa: S506 - _StrictLoader is a SafeLoader
    except yaml.YAMLError as exc:
        raise error(f"{where}: not valid YAML ({exc})".replace("\n", " ")) from None
    except RecursionError:
        raise error(f"{where}: nested too deeply") from None
    except ValueError as exc:  # an integer of more digits than Python converts (4300)
        raise error(f"{where}: a value cannot be read ({str(exc).split(';')[0]})") from None


def _depth(value: Any, limit: int) -> int:
    """Nesting depth of lists and mappings, counted without recursion (stops past ``limit``)."""
    deepest, stack = 0, [(value, 1)]
    while stack and deepest <= limit:
        v, d = stack.pop()
        if isinstance(v, (list, dict)):
            deepest = max(deepest, d)
            stack.extend((x, d + 1) for x in (v.values() if isinstance(v, dict) else v))
    return deepest


def load_data(path: Path, where: str | None = None, error: type[Exception] = SystemStructureError) -> Any:
    """Read a YAML file with :func:`load_yaml`, or a ``.json`` file within the same bounds
    (size, nesting depth; duplicate keys refused).

    Raises
    ------
    SystemStructureError (or ``error``)
        Unreadable file, invalid content, too large or nested too deeply, in one line.
    """
    if Path(path).suffix.lower() != ".json":
        return load_yaml(path, where, error)
    where = where or str(path)

    def no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for k, v in pairs:
            if k in out:
                raise error(f"{where}: duplicate key {k!r}")
            out[k] = v
        return out

    try:
        raw = read_limited(Path(path), MAX_YAML_BYTES, where, error, "an input file")
        data = json.loads(raw.decode("utf-8"), object_pairs_hook=no_duplicates)
    except UnicodeDecodeError:
        raise error(f"{where}: not UTF-8 text") from None
    except RecursionError:
        raise error(f"{where}: nested too deeply") from None
    except ValueError as exc:
        raise error(f"{where}: not valid JSON ({exc})") from None
    if _depth(data, MAX_YAML_DEPTH) > MAX_YAML_DEPTH:
        raise error(f"{where}: nested deeper than {MAX_YAML_DEPTH} levels")
    return data


def _merge(base: Any, over: Any) -> Any:
    """``extends:`` semantics: mappings merge key by key (recursively), anything else replaces
    (connections are merged by their target, see :func:`_merge_connections`)."""
    if isinstance(base, Mapping) and isinstance(over, Mapping):
        out = dict(base)
        for k, v in over.items():
            out[k] = _merge(base[k], v) if k in base else v
        return out
    return over


def _target(raw: Any) -> str | None:
    if isinstance(raw, (list, tuple)) and len(raw) == 2:
        return str(raw[1])
    if isinstance(raw, Mapping) and "to" in raw:
        return str(raw["to"])
    return None


def _merge_connections(base: Any, over: Any) -> Any:
    """An extending file's connections replace the base's connection to the same input and add
    the others (an input has one source)."""
    if not isinstance(base, list) or not isinstance(over, list):
        return over
    replaced = {_target(c): c for c in over if _target(c) is not None}
    out = [replaced.pop(_target(c), c) for c in base]
    return out + [c for c in over if _target(c) in replaced]


def did_you_mean(name: str, candidates: list[str] | tuple[str, ...], n: int = 3) -> str:
    """`` (did you mean a, b?)`` for the close matches of ``name`` among ``candidates`` (difflib), else ``""``."""
    import difflib

    close = difflib.get_close_matches(name, list(candidates), n=n, cutoff=0.6)
    return f" (did you mean {', '.join(close)}?)" if close else ""


def systems_dir() -> Path:
    """The folder holding the bundled systems (``fuzzycosim/systems``)."""
    return Path(__file__).resolve().parent.parent / "systems"


def _resolve_extends(data: Any, path: Path, depth: int = 0) -> Any:
    """The file's mapping with its ``extends:`` chain applied (base first, this file over it)."""
    if not isinstance(data, Mapping) or "extends" not in data:
        return data
    if depth >= MAX_EXTENDS:
        raise SystemStructureError(f"{path.name}: 'extends' chains deeper than {MAX_EXTENDS} files (a cycle?)")
    ref = str(data["extends"])
    base_path = Path(ref) if Path(ref).suffix in (".yaml", ".yml") else Path(f"{ref}.yaml")
    if not base_path.is_absolute():
        base_path = path.parent / base_path
    if not base_path.exists() and not Path(ref).is_absolute() and ".." not in Path(ref).parts:
        # a bundled system (extends: pendulum-ffb) or base (extends: car, extends: bases/car),
        # also from a copy of a bundled file in another folder
        rel = Path(ref) if Path(ref).suffix in (".yaml", ".yml") else Path(f"{ref}.yaml")
        bundled = [systems_dir() / rel, systems_dir() / "bases" / rel]
        base_path = next((b for b in bundled if b.is_file()), base_path)
    if not base_path.exists():
        import difflib

        names = sorted({q.stem for q in (*systems_dir().glob("*.yaml"), *systems_dir().glob("bases/*.yaml"))})
        close = difflib.get_close_matches(ref, names, n=3)
        raise SystemStructureError(f"{path.name}: extends {ref!r}, but neither {base_path} nor a bundled system "
                                   f"of that name exists" + (f" (did you mean {', '.join(close)}?)" if close else ""))
    base = _resolve_extends(load_yaml(base_path), base_path, depth + 1)
    if not isinstance(base, Mapping):
        raise SystemStructureError(f"{base_path.name}: the file must hold a mapping")
    over = {k: v for k, v in data.items() if k != "extends"}
    merged = _merge({k: v for k, v in base.items() if k != "extends"},
                    {k: v for k, v in over.items() if k != "connections"})
    if "connections" in over:
        merged["connections"] = _merge_connections(base.get("connections"), over["connections"])
    return merged


def whole_number(value: Any, where: str, low: int = 1, high: int = 2**31 - 1) -> int:
    """An integer setting (``record_decimation``, ``samples``) in ``[low, high]``: an ``int``,
    or a number or text that is one (``2.0``, ``"4"``); ``2.7``, a list or ``true`` are refused.

    Raises
    ------
    SystemStructureError
        Not a whole number, or outside the range.
    """
    number: Any = value
    if isinstance(value, str):
        try:
            number = float(value.strip()) if value.strip() else value
        except ValueError:
            number = value
    if isinstance(number, bool) or not isinstance(number, (int, float)) or (
            isinstance(number, float) and not number.is_integer()):
        raise SystemStructureError(f"{where} must be a whole number, got {value!r}")
    if not low <= number <= high:
        raise SystemStructureError(f"{where} = {value!r} is outside [{low}, {high}]")
    return int(number)


def _record_patterns(raw: Any, where: str) -> list[str]:
    """``record:``: a list of name patterns, or one pattern."""
    if raw is None or raw == []:
        return ["*"]
    if isinstance(raw, str):
        return [raw]
    if not isinstance(raw, list) or not all(isinstance(r, str) for r in raw):
        raise SystemStructureError(f"{where}: 'record' must be a list of variable names or patterns, got {raw!r}"[:300])
    return list(raw)


def _require(d: Mapping[str, Any], key: str, where: str) -> Any:
    if key not in d:
        raise SystemStructureError(f"{where}: missing key {key!r}")
    return d[key]


def parse_metrics(raw: Mapping[str, Any], where: str) -> list[MetricSpec]:
    """Metric definitions (a scenario's ``metrics:`` mapping, or a sweep's) as specs.

    Raises
    ------
    SystemStructureError
        Unknown kind, missing variable, a ``settle`` metric without threshold.
    """
    if not isinstance(raw, Mapping):
        raise SystemStructureError(f"{where}: 'metrics' must be a mapping of name to definition")
    metrics = []
    for mname, mraw in raw.items():
        mw = f"{where}: metric {mname}"
        if not isinstance(mraw, Mapping):
            raise SystemStructureError(f"{mw}: must be a mapping with kind and variable")
        check_keys(mraw, METRIC_KEYS, mw)
        kind = str(_require(mraw, "kind", mw))
        if kind not in ("rms", "max_abs", "final_abs", "min", "max", "settle", "std"):
            raise SystemStructureError(f"{mw}: unknown kind {kind!r}")
        if kind == "settle" and mraw.get("threshold") is None:
            raise SystemStructureError(f"{mw}: kind settle needs a threshold")
        metrics.append(
            MetricSpec(
                name=str(mname),
                kind=kind,
                variable=str(_require(mraw, "variable", mw)),
                start=None if mraw.get("start") is None else evaluate_number(mraw["start"], mw),
                end=None if mraw.get("end") is None else evaluate_number(mraw["end"], mw),
                unit=str(mraw.get("unit", "")),
                description=str(mraw.get("description", "")),
                threshold=None if mraw.get("threshold") is None else evaluate_number(mraw["threshold"], mw),
            )
        )
    return metrics


def load_yaml_system(path: Path) -> SystemStructure:
    """A system from a YAML file, its ``extends:`` chain applied.

    Raises
    ------
    SystemStructureError
        Unreadable file, invalid YAML or invalid content.
    """
    data = _resolve_extends(load_yaml(path, str(path.name)), path)
    return _parse(data, str(path.name), path)


def _parse(data: Mapping[str, Any], where: str, source: Path | None) -> SystemStructure:
    if not isinstance(data, Mapping):
        raise SystemStructureError(f"{where}: the file must hold a mapping")
    check_keys(data, SYSTEM_KEYS, where)
    name = str(_require(data, "name", where))
    comps_raw = _require(data, "components", where)
    if not isinstance(comps_raw, Mapping) or not comps_raw:
        raise SystemStructureError(f"{where}: 'components' must be a non-empty mapping")
    components = {}
    for cname, craw in comps_raw.items():
        cw = f"{where}: component {cname}"
        if not isinstance(craw, Mapping):
            raise SystemStructureError(f"{cw}: must be a mapping with 'fmu'")
        check_keys(craw, COMPONENT_KEYS, cw)
        params_raw = craw.get("parameters") or {}
        if not isinstance(params_raw, Mapping):
            raise SystemStructureError(f"{cw}: 'parameters' must be a mapping of name to value, "
                                       f"got {type(params_raw).__name__}")
        params = {str(k): _parameter_value(v, f"{cw} parameter {k}") for k, v in params_raw.items()}
        dec = craw.get("decimation", 1)
        if not isinstance(dec, int) or isinstance(dec, bool):
            raise SystemStructureError(f"{cw}: decimation must be an integer, got {dec!r}")
        components[str(cname)] = Component(str(cname), str(_require(craw, "fmu", cw)), params, dec)
    connections = []
    for key, kind in (("connections", list), ("plots", list), ("design", Mapping)):
        if data.get(key) is not None and not isinstance(data[key], kind):
            raise SystemStructureError(f"{where}: '{key}' must be a {'list' if kind is list else 'mapping'}, "
                                       f"got {type(data[key]).__name__}")
    for i, raw in enumerate(data.get("connections") or []):
        cw = f"{where}: connection {i + 1}"
        explicit = False
        if isinstance(raw, (list, tuple)) and len(raw) == 2:
            src, dst, factor, offset = raw[0], raw[1], 1.0, 0.0
        elif isinstance(raw, Mapping):
            check_keys(raw, CONNECTION_KEYS, cw)
            src, dst = _require(raw, "from", cw), _require(raw, "to", cw)
            factor = evaluate_number(raw.get("factor", 1.0), f"{cw} factor")
            offset = evaluate_number(raw.get("offset", 0.0), f"{cw} offset")
            explicit = "factor" in raw or "offset" in raw
        else:
            raise SystemStructureError(f"{cw}: expected [from, to] or a mapping with from/to")
        split_variable(str(src), cw)
        split_variable(str(dst), cw)
        connections.append(Connection(str(src), str(dst), factor, offset, explicit))
    metrics = parse_metrics(data.get("metrics") or {}, where)
    for p in data.get("plots") or []:
        if not isinstance(p, Mapping):
            raise SystemStructureError(f"{where}: each plot must be a mapping with 'file'")
        check_keys(p, PLOT_KEYS, f"{where}: plot")
    plots = [
        PlotSpec(
            file=str(_require(p, "file", f"{where}: plot")),
            title=str(p.get("title", "")),
            panels=list(p.get("panels") or []),
            compare_with=p.get("compare_with"),
        )
        for p in (data.get("plots") or [])
    ]
    system = SystemStructure(
        name=name,
        description=str(data.get("description", "")),
        components=components,
        connections=connections,
        stop_time=evaluate_number(_require(data, "stop_time", where), f"{where}: stop_time"),
        step_size=evaluate_number(_require(data, "step_size", where), f"{where}: step_size"),
        start_time=evaluate_number(data.get("start_time", 0.0), f"{where}: start_time"),
        study=Study(
            algorithm=str(data.get("algorithm", "gauss-seidel")),
            record=_record_patterns(data.get("record"), where),
            record_decimation=whole_number(data.get("record_decimation", 1), f"{where}: record_decimation"),
            metrics=metrics,
            plots=plots,
            design=dict(data["design"]) if data.get("design") else None,
        ),
        source=source,
    )
    system.validate()
    return system
