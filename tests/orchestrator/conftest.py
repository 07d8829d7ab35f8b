"""The C test FMUs (``tests/fmus/typed``: FMI 2.0, ``tests/fmus/typed3``: FMI 3.0), compiled
once per module that uses them."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import ModuleType

import pytest

FMUS = Path(__file__).resolve().parent.parent / "fmus"


def _builder(folder: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(f"{folder}_fmu", FMUS / folder / "__init__.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def typed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``Typed.fmu`` (FMI 2.0: a variable of every type, termination, no state support)."""
    return _builder("typed").build_typed(tmp_path_factory.mktemp("typed"))


@pytest.fixture(scope="module")
def typed3(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``Typed3.fmu`` (FMI 3.0: arrays, Float64/Int32/Int64/Boolean/String, termination)."""
    return _builder("typed3").build_typed3(tmp_path_factory.mktemp("typed3"))


@pytest.fixture(scope="module")
def typed3_wide(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``Typed3Wide.fmu``: Typed3 with Int64 and UInt64 parameters and a Binary output and input."""
    return _builder("typed3").build_typed3(tmp_path_factory.mktemp("typed3w"), wide=True)
