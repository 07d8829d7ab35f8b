"""Fuzz the YAML system loader, the sweep-specification loader and the scenario reader:
no input produces anything but their one typed error (one line) or a valid result."""

from __future__ import annotations

import os
from pathlib import Path

import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fuzzycosim.orchestrator.errors import SystemStructureError
from fuzzycosim.orchestrator.loader import systems_dir
from fuzzycosim.orchestrator.scenario import Scenario, load_scenario
from fuzzycosim.orchestrator.structure import SystemStructure, load_yaml_system

SYSTEM = (systems_dir() / "pendulum-ffb.yaml").read_text()
SCENARIO = (systems_dir() / "scenarios" / "pendulum-step-disturbance.yaml").read_text()

_SETTINGS = settings(max_examples=int(os.environ.get("FUZZ_EXAMPLES", "150")), deadline=None,
                     suppress_health_check=[HealthCheck.function_scoped_fixture])

# YAML's own vocabulary, so that mutations reach the loader's checks and not only the parser
_TOKENS = st.sampled_from(["&a ", "*a", "!!python/object:os.system ", "{", "}", "[", "]", ": ", "- ", "\n  ",
                           "<<: *a", ".inf", ".nan", "-1e400", "1e400", "~", "null", "'", '"', "?", "%YAML 1.1\n",
                           "---\n", "...\n", "\t", "\x00", "extends: x.yaml", "fmu: ../../x", "decimation: 0",
                           "time: .nan", "value: .inf", "action: bias", "events: ", "model: plant"])


def _mutations() -> st.SearchStrategy:
    return st.tuples(st.floats(0, 1), st.integers(0, 120), st.lists(st.one_of(_TOKENS, st.text(max_size=12)),
                                                                     max_size=6))


def _splice(text: str, where: float, cut: int, parts: list[str]) -> str:
    i = int(where * len(text))
    return text[:i] + "".join(parts) + text[i + cut:]


def _one_line(exc: Exception) -> None:
    assert str(exc) and "\n" not in str(exc).strip(), repr(exc)


def _check(tmp_path: Path, text: str, suffix: str, load, kind: type) -> object:  # noqa: ANN001
    """Write ``text``, load it: the loader's one-line error or a ``kind``."""
    p = tmp_path / f"fuzz{suffix}"
    p.write_text(text, encoding="utf-8", errors="surrogatepass")
    try:
        result = load(p)
    except SystemStructureError as exc:
        _one_line(exc)
        return None
    assert isinstance(result, kind)
    return result


def _system(tmp_path: Path, text: str) -> None:
    _check(tmp_path, text, ".yaml", load_yaml_system, SystemStructure)


def _scenario(tmp_path: Path, text: str, suffix: str = ".yaml") -> None:
    result = _check(tmp_path, text, suffix, load_scenario, Scenario)
    if result is not None:
        assert all(0 <= e.time < float("inf") for e in result.events)


@_SETTINGS
@given(_mutations())
def test_system_file_mutations(tmp_path: Path, m: tuple) -> None:
    _system(tmp_path, _splice(SYSTEM, *m))


@_SETTINGS
@given(st.text(max_size=300))
def test_system_file_random_text(tmp_path: Path, text: str) -> None:
    _system(tmp_path, text)


@_SETTINGS
@given(st.recursive(st.one_of(st.none(), st.booleans(), st.floats(), st.integers(), st.text(max_size=8)),
                    lambda kids: st.one_of(st.lists(kids, max_size=4),
                                           st.dictionaries(st.sampled_from(
                                               ["name", "components", "connections", "fmu", "parameters",
                                                "stop_time", "step_size", "record", "metrics", "plots",
                                                "design", "from", "to", "x"]), kids, max_size=5)),
                    max_leaves=30))
def test_system_file_random_structures(tmp_path: Path, data: object) -> None:
    _system(tmp_path, yaml.safe_dump(data))


@_SETTINGS
@given(_mutations())
def test_scenario_mutations(tmp_path: Path, m: tuple) -> None:
    _scenario(tmp_path, _splice(SCENARIO, *m))


@_SETTINGS
@given(st.text(max_size=300), st.sampled_from([".yaml", ".json"]))
def test_scenario_random_text(tmp_path: Path, text: str, suffix: str) -> None:
    _scenario(tmp_path, text, suffix)
