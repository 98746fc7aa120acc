"""What a sensor's output array means: one name and unit per element, its shape, and the settings.

A :class:`FeatureSpec` travels with every dataset and policy that a sensor's
output feeds, so that a policy is never run on features laid out or produced
differently from those it was trained on: two specs are equal (and have equal
fingerprints) exactly when the sensor kind and every setting are the same.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from typing import Any

ParamValue = bool | int | float | str | tuple["ParamValue", ...]
"""A JSON-safe setting: a scalar or a (nested) tuple of scalars."""


def _freeze_value(value: Any, key: str) -> ParamValue:
    """``value`` as a hashable, JSON-safe :data:`ParamValue` (lists become tuples)."""
    if isinstance(value, list | tuple):
        return tuple(_freeze_value(v, key) for v in value)
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"FeatureSpec: param {key!r} must be finite, got {value}")
    if isinstance(value, bool | int | float | str):
        return value
    raise ValueError(f"FeatureSpec: param {key!r} has unsupported type {type(value).__name__}")


def _thaw_value(value: ParamValue) -> Any:
    """The JSON form of a :data:`ParamValue` (tuples become lists)."""
    if isinstance(value, tuple):
        return [_thaw_value(v) for v in value]
    return value


def normalize_params(params: Any) -> tuple[tuple[str, ParamValue], ...]:
    """Settings as ``((key, value), ...)`` sorted by key, from a mapping or pairs.

    Sorting makes equality independent of the order the settings were given in.
    """
    items = list(params.items()) if isinstance(params, dict) else [tuple(p) for p in params]
    for item in items:
        if len(item) != 2 or not isinstance(item[0], str) or not item[0]:
            raise ValueError(f"FeatureSpec: params must be (non-empty str, value) pairs, got {item!r}")
    keys = [k for k, _ in items]
    if len(set(keys)) != len(keys):
        raise ValueError(f"FeatureSpec: duplicate param keys in {keys}")
    return tuple(sorted((k, _freeze_value(v, k)) for k, v in items))


@dataclass(frozen=True, eq=False)
class FeatureSpec:
    """Layout and provenance of one sensor's output array.

    Attributes:
        names: one name per element of the flattened (C-order) array, unique.
        units: one unit per element, parallel to ``names`` (``"m"``, ``"m/s"``, ``"rad"``,
            ``"1"`` for flags and dimensionless values).
        shape: the array's shape; ``prod(shape) == len(names)``.
        sensor: the sensor kind (a :class:`~drive_il.config.SensorKind` value).
        params: the sensor's settings as ``(key, value)`` pairs, normalised to sorted order
            with lists turned into tuples, so equal settings give equal specs.

    Equality is equality of :meth:`canonical_json`, so that ``a == b`` exactly when
    ``a.fingerprint() == b.fingerprint()`` (Python alone would call ``60 == 60.0`` and
    ``1 == True`` equal although their JSON differs).
    """

    names: tuple[str, ...]
    units: tuple[str, ...]
    shape: tuple[int, ...]
    sensor: str
    params: tuple[tuple[str, ParamValue], ...] = ()

    def __post_init__(self) -> None:
        names, units = tuple(self.names), tuple(self.units)
        shape = tuple(self.shape)
        if not all(isinstance(n, str) and n for n in names):
            raise ValueError("FeatureSpec: names must be non-empty strings")
        if len(set(names)) != len(names):
            raise ValueError("FeatureSpec: names must be unique")
        if not all(isinstance(u, str) and u for u in units):
            raise ValueError("FeatureSpec: units must be non-empty strings")
        if len(units) != len(names):
            raise ValueError(f"FeatureSpec: {len(names)} names but {len(units)} units")
        if not shape or not all(isinstance(d, int) and not isinstance(d, bool) and d > 0 for d in shape):
            raise ValueError(f"FeatureSpec: shape must be a non-empty tuple of positive ints, got {shape}")
        if math.prod(shape) != len(names):
            raise ValueError(f"FeatureSpec: shape {shape} has {math.prod(shape)} elements, not {len(names)}")
        if not isinstance(self.sensor, str) or not self.sensor:
            raise ValueError("FeatureSpec: sensor must be a non-empty string")
        object.__setattr__(self, "names", names)
        object.__setattr__(self, "units", units)
        object.__setattr__(self, "shape", shape)
        object.__setattr__(self, "params", normalize_params(self.params))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, FeatureSpec):
            return NotImplemented
        return self.canonical_json() == other.canonical_json()

    def __hash__(self) -> int:
        return hash(self.canonical_json())

    @property
    def size(self) -> int:
        """Number of elements, ``prod(shape)``."""
        return len(self.names)

    def param(self, key: str) -> ParamValue:
        """The setting ``key``; ``KeyError`` if the sensor has none by that name."""
        for k, v in self.params:
            if k == key:
                return v
        raise KeyError(key)

    def to_json(self) -> dict[str, Any]:
        """A JSON-safe dict (lists, str, numbers) that :meth:`from_json` turns back into an equal spec."""
        return {
            "sensor": self.sensor,
            "shape": list(self.shape),
            "names": list(self.names),
            "units": list(self.units),
            "params": {k: _thaw_value(v) for k, v in self.params},
        }

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> FeatureSpec:
        """Inverse of :meth:`to_json`; ``ValueError`` on a malformed document."""
        if not isinstance(d, dict):
            raise ValueError(f"FeatureSpec: expected a JSON object, got {type(d).__name__}")
        expected = {"sensor", "shape", "names", "units", "params"}
        if set(d) != expected:
            raise ValueError(f"FeatureSpec: expected keys {sorted(expected)}, got {sorted(d)}")
        if not isinstance(d["params"], dict):
            raise ValueError("FeatureSpec: params must be a JSON object")
        for key in ("shape", "names", "units"):
            if not isinstance(d[key], list):
                raise ValueError(f"FeatureSpec: {key} must be a JSON array")
        return cls(
            names=tuple(d["names"]),
            units=tuple(d["units"]),
            shape=tuple(d["shape"]),
            sensor=d["sensor"],
            params=normalize_params(d["params"]),
        )

    def canonical_json(self) -> str:
        """The compact, key-sorted JSON text that :meth:`fingerprint` hashes."""
        return json.dumps(self.to_json(), sort_keys=True, separators=(",", ":"), allow_nan=False)

    def fingerprint(self) -> str:
        """sha256 hex digest of :meth:`canonical_json`: equal specs, equal fingerprints."""
        return hashlib.sha256(self.canonical_json().encode()).hexdigest()
