"""Helpers for the tests of the benchmark scripts under ``benchmarks/``."""

from __future__ import annotations

import importlib.util
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from types import ModuleType

import pytest

BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"


@contextmanager
def _imported(name: str) -> Iterator[ModuleType]:
    """``benchmarks/<name>.py`` imported as a module for the ``with`` block (the scripts are not a package).

    It stays in ``sys.modules`` meanwhile: a script's dataclasses look their module up while being built.
    """
    spec = importlib.util.spec_from_file_location(name, BENCHMARKS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    try:
        spec.loader.exec_module(module)
        yield module
    finally:
        sys.modules.pop(spec.name, None)


@pytest.fixture(scope="session")
def benchmark_script():
    """The context manager that imports ``benchmarks/<name>.py``: ``with benchmark_script(name) as module``."""
    return _imported
