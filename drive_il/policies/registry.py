"""Policies by name, for the CLI and for process pools (factories are picklable module functions)."""

from __future__ import annotations

import difflib
from collections.abc import Callable
from functools import partial
from pathlib import Path

from drive_il.config import Scenario
from drive_il.errors import PolicyError
from drive_il.experts.factory import make_expert
from drive_il.experts.on_sensor import NAME as EXPERT_ON_SENSOR
from drive_il.experts.on_sensor import make_expert_on_sensor
from drive_il.policies.autopilot import Autopilot
from drive_il.policies.base import Policy
from drive_il.policies.lookahead import LookaheadPolicy

PolicyFactory = Callable[[Scenario], Policy]

_BUILTIN: dict[str, Callable[[Scenario], Policy]] = {
    "autopilot": lambda scenario: Autopilot(),
    "lookahead": lambda scenario: LookaheadPolicy.for_scenario(scenario),
    "expert": lambda scenario: make_expert(scenario),
    EXPERT_ON_SENSOR: lambda scenario: make_expert_on_sensor(scenario),
}


def builtin_policies() -> list[str]:
    return sorted(_BUILTIN)


def _build(name: str, scenario: Scenario) -> Policy:
    return _BUILTIN[name](scenario)


def policy_factory(name: str) -> PolicyFactory:
    """A picklable factory for the policy called ``name``, the student saved in folder ``name``, or your
    own ``module:function`` (a module-level ``scenario -> Policy`` function: pool workers import it by name).

    Unknown names are a :class:`PolicyError`.
    """
    if Path(name).is_dir():
        from drive_il.learning.students import student_factory

        return student_factory(name)
    if ":" in name and name not in _BUILTIN:
        return _imported(name)
    if name not in _BUILTIN:
        close = difflib.get_close_matches(name, list(_BUILTIN), n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise PolicyError(
            f"--policy: unknown policy {name!r}{hint}; available: {', '.join(builtin_policies())}, "
            "or a student folder, or module:function"
        )
    return partial(_build, name)


def _imported(name: str) -> PolicyFactory:
    """``module:function`` imported, checked to be a callable a worker can import by the same name."""
    import importlib
    import os
    import sys

    if (
        os.getcwd() not in sys.path
    ):  # as `python -m` would: your module beside you (spawned workers inherit it)
        sys.path.insert(0, os.getcwd())
    module_name, _, attr = name.partition(":")
    try:
        factory = getattr(importlib.import_module(module_name), attr)
    except (ImportError, AttributeError, ValueError) as exc:
        raise PolicyError(f"--policy {name}: cannot import it: {exc}") from None
    if not callable(factory):
        raise PolicyError(f"--policy {name}: not a function (expected scenario -> Policy)")
    if getattr(factory, "__qualname__", attr) != attr:
        raise PolicyError(
            f"--policy {name}: define the factory at module level (pool workers import it by name)"
        )
    return factory
