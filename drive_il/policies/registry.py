"""Policies by name, for the CLI and for process pools (factories are picklable module functions)."""

from __future__ import annotations

import difflib
from collections.abc import Callable
from functools import partial
from pathlib import Path

from drive_il.config import Scenario
from drive_il.errors import PolicyError
from drive_il.experts.factory import make_expert
from drive_il.policies.autopilot import Autopilot
from drive_il.policies.base import Policy
from drive_il.policies.lookahead import LookaheadPolicy

PolicyFactory = Callable[[Scenario], Policy]

_BUILTIN: dict[str, Callable[[Scenario], Policy]] = {
    "autopilot": lambda scenario: Autopilot(),
    "lookahead": lambda scenario: LookaheadPolicy.for_scenario(scenario),
    "expert": lambda scenario: make_expert(scenario),
}


def builtin_policies() -> list[str]:
    return sorted(_BUILTIN)


def _build(name: str, scenario: Scenario) -> Policy:
    return _BUILTIN[name](scenario)


def policy_factory(name: str) -> PolicyFactory:
    """A picklable factory for the policy called ``name``, or for the student saved in folder ``name``.

    Unknown names are a :class:`PolicyError`.
    """
    if Path(name).is_dir():
        from drive_il.learning.students import student_factory

        return student_factory(name)
    if name not in _BUILTIN:
        close = difflib.get_close_matches(name, list(_BUILTIN), n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise PolicyError(
            f"--policy: unknown policy {name!r}{hint}; available: {', '.join(builtin_policies())}, "
            "or a student folder"
        )
    return partial(_build, name)
