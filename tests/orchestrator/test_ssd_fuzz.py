"""Fuzz the SSD reader: no input produces anything but a SystemStructureError or a system."""

from __future__ import annotations

from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from ssd_samples import GOOD_SSD

from fuzzycosim.orchestrator.errors import SystemStructureError
from fuzzycosim.orchestrator.ssp import read_ssd
from fuzzycosim.orchestrator.structure import SystemStructure

BASE = GOOD_SSD.replace("{fmus}", "/nonexistent").replace("{extra_connection}", "")

_SETTINGS = settings(max_examples=int(__import__("os").environ.get("FUZZ_EXAMPLES", "150")), deadline=None,
                     suppress_health_check=[HealthCheck.function_scoped_fixture])


def _check(tmp_path: Path, data: bytes) -> None:
    p = tmp_path / "fuzz.ssd"
    p.write_bytes(data)
    try:
        result = read_ssd(p)
    except SystemStructureError as exc:
        assert str(exc)
    else:
        assert isinstance(result, SystemStructure)


@_SETTINGS
@given(st.binary(max_size=400))
def test_random_bytes(tmp_path: Path, data: bytes) -> None:
    _check(tmp_path, data)


@_SETTINGS
@given(st.integers(0, len(BASE)), st.integers(0, 200), st.text(max_size=40))
def test_splice_mutations(tmp_path: Path, start: int, length: int, insert: str) -> None:
    """Delete a slice of a valid SSD and insert random text in its place."""
    text = BASE[:start] + insert + BASE[start + length:]
    _check(tmp_path, text.encode("utf-8", "surrogatepass"))


ATTRS = ["factor=\"1000\"", 'value="0.02"', 'value="2"', 'baseStepSize="0.001"', 'stopTime="0.01"',
         'kind="output"', 'kind="input"', 'unit="kN"', 'startConnector="y[1]"', 'name="plant"']


@_SETTINGS
@given(st.sampled_from(ATTRS), st.text(alphabet=st.characters(blacklist_categories=("Cs",)), max_size=12))
def test_attribute_values(tmp_path: Path, attr: str, value: str) -> None:
    """Replace an attribute value by arbitrary text (escaped, so the XML stays well-formed)."""
    from xml.sax.saxutils import quoteattr

    key = attr.split("=")[0]
    text = BASE.replace(attr, f"{key}={quoteattr(value)}", 1)
    _check(tmp_path, text.encode())
