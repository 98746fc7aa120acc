"""JSON objects into frozen dataclasses, checked field by field, with one-line errors.

A report reads its folder once: each file becomes a dataclass whose fields say what they hold, so
the rendering code never indexes a dict by string and a malformed file stops the report with one
line that names the file and the field (``eval/bc_800.json: summary.mean_speed_mps: expected a
number, got 'fast'``). Keys a dataclass does not name are ignored: result files gain fields as the
project grows, and a report of an older or newer folder must still read what it knows.
"""

from __future__ import annotations

import enum
import json
import math
import types
import typing
from dataclasses import MISSING, fields
from pathlib import Path
from typing import Any, TypeVar

from drive_il.errors import DriveILError

T = TypeVar("T")


class RunFolderError(DriveILError):
    """A folder lacks a file the report needs, or one of its files is malformed (one line: file and field)."""


def read_json(path: Path, hint: str = "is this a finished `drive-il run` folder?") -> Any:
    """The parsed file; a missing or unreadable one is a :class:`RunFolderError`."""
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise RunFolderError(f"{path}: missing ({hint})") from None
    except (OSError, ValueError) as exc:
        raise RunFolderError(f"{path}: cannot read: {exc}") from None


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise RunFolderError(f"{where}: expected a number, got {value!r}"[:200])
    return float(value)


def coerce(value: Any, hint: Any, where: str) -> Any:
    """``value`` as type ``hint``: int, float (null is NaN), bool, str, ``X | None``, ``tuple[X, ...]``,
    ``tuple[X, Y]``, ``dict[str, X]``, an enum (by value) or a dataclass (recursively)."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        (inner,) = [a for a in args if a is not type(None)]
        return coerce(value, inner, where)
    if hint is float:
        return math.nan if value is None else _number(value, where)
    if hint is int:
        number = _number(value, where)
        if not number.is_integer():
            raise RunFolderError(f"{where}: expected an integer, got {value!r}")
        return int(number)
    if hint is bool or hint is str:
        if not isinstance(value, hint):
            raise RunFolderError(
                f"{where}: expected {'true/false' if hint is bool else 'a string'}, got {value!r}"[:200]
            )
        return value
    if origin is tuple:
        if not isinstance(value, list | tuple):
            raise RunFolderError(f"{where}: expected a list, got {value!r}"[:200])
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(coerce(v, args[0], f"{where}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise RunFolderError(f"{where}: expected {len(args)} values, got {len(value)}")
        return tuple(coerce(v, a, f"{where}[{i}]") for i, (v, a) in enumerate(zip(value, args, strict=True)))
    if origin is dict:
        if not isinstance(value, dict):
            raise RunFolderError(f"{where}: expected an object, got {value!r}"[:200])
        return {str(k): coerce(v, args[1], at(where, str(k))) for k, v in value.items()}
    if isinstance(hint, type) and issubclass(hint, enum.Enum):
        try:
            return hint(value)
        except ValueError:
            choices = ", ".join(str(m.value) for m in hint)
            raise RunFolderError(f"{where}: expected one of {choices}, got {value!r}"[:200]) from None
    if isinstance(hint, type) and hasattr(hint, "__dataclass_fields__"):
        return parse(hint, value, where)
    raise TypeError(f"{where}: no reader for {hint!r}")  # a bug in a dataclass of this package


def parse(cls: type[T], doc: Any, where: str, *, renamed: dict[str, str] | None = None) -> T:
    """A ``cls`` from the JSON object ``doc``; ``renamed`` maps JSON keys to field names (``return``).

    A field with a default may be missing (older folders); a float or ``X | None`` field may be null.
    """
    if not isinstance(doc, dict):
        raise RunFolderError(f"{where}: expected an object, got {type(doc).__name__}")
    doc = {(renamed or {}).get(k, k): v for k, v in doc.items()}
    hints = typing.get_type_hints(cls)
    values = {}
    for f in fields(cls):
        if f.name not in doc:
            if f.default is not MISSING or f.default_factory is not MISSING:
                continue
            hint = hints[f.name]
            if hint is float:
                values[f.name] = math.nan
                continue
            if type(None) in typing.get_args(hint):
                values[f.name] = None
                continue
            raise RunFolderError(f"{at(where, f.name)}: missing")
        values[f.name] = coerce(doc[f.name], hints[f.name], at(where, f.name))
    return cls(**values)


def at(where: str, name: str) -> str:
    """``FILE: a.b`` for field ``b`` of ``FILE: a``; ``FILE: b`` for a top-level field of ``FILE``."""
    return f"{where}.{name}" if ": " in where else f"{where}: {name}"
