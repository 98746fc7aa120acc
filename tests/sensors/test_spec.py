from __future__ import annotations

import json

import pytest

from drive_il.config import KinematicsSensorConfig, LidarSensorConfig, OccupancyGridSensorConfig
from drive_il.sensors import FeatureSpec, make_sensor


def spec(**overrides) -> FeatureSpec:
    fields = {
        "names": ("a.x_m", "a.v_mps", "b.x_m", "b.v_mps"),
        "units": ("m", "m/s", "m", "m/s"),
        "shape": (2, 2),
        "sensor": "kinematics",
        "params": (("range_m", 60.0), ("cells", (12, 5)), ("flag", True), ("mode", "fast")),
    }
    fields.update(overrides)
    return FeatureSpec(**fields)


def test_json_round_trip_gives_an_equal_spec():
    original = spec()
    document = json.loads(json.dumps(original.to_json()))
    restored = FeatureSpec.from_json(document)
    assert restored == original
    assert restored.fingerprint() == original.fingerprint()
    assert restored.params == original.params
    assert restored.param("cells") == (12, 5)
    assert hash(restored) == hash(original)


def test_params_are_order_independent_and_lists_become_tuples():
    a = spec(params={"range_m": 60.0, "cells": [12, 5]})
    b = spec(params=(("cells", (12, 5)), ("range_m", 60.0)))
    assert a == b and a.fingerprint() == b.fingerprint()
    assert a.params == (("cells", (12, 5)), ("range_m", 60.0))


@pytest.mark.parametrize(
    "change",
    [
        {"params": (("range_m", 50.0),)},
        {"params": (("range_m", 60),)},
        {"sensor": "lidar"},
        {"units": ("m", "m/s", "m", "m")},
        {"shape": (4,)},
        {"names": ("a.x_m", "a.v_mps", "b.x_m", "b.w_mps")},
    ],
)
def test_any_difference_changes_equality_and_fingerprint(change):
    base = spec(params=(("range_m", 60.0),))
    other = spec(**{"params": (("range_m", 60.0),), **change})
    assert other != base
    assert other.fingerprint() != base.fingerprint()


def test_fingerprint_is_the_sha256_of_canonical_json():
    s = spec()
    assert len(s.fingerprint()) == 64
    assert json.loads(s.canonical_json()) == s.to_json()
    assert " " not in s.canonical_json()


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"units": ("m", "m/s", "m")}, "units"),
        ({"shape": (3, 2)}, "elements"),
        ({"shape": (2, 0)}, "positive"),
        ({"shape": ()}, "positive"),
        ({"names": ("a", "a", "b", "c")}, "unique"),
        ({"names": ("a", "", "b", "c")}, "non-empty"),
        ({"sensor": ""}, "sensor"),
        ({"params": (("x", float("nan")),)}, "finite"),
        ({"params": (("x", {"nested": 1}),)}, "unsupported"),
        ({"params": (("x", 1), ("x", 2))}, "duplicate"),
        ({"params": (("", 1),)}, "pairs"),
    ],
)
def test_invalid_specs_are_refused(change, message):
    with pytest.raises(ValueError, match=message):
        spec(**change)


@pytest.mark.parametrize(
    "document",
    [
        [],
        {"sensor": "kinematics"},
        {**spec().to_json(), "extra": 1},
        {**spec().to_json(), "params": [["range_m", 60.0]]},
        {**spec().to_json(), "names": "a.x_m"},
    ],
)
def test_malformed_json_is_refused(document):
    with pytest.raises(ValueError, match="FeatureSpec"):
        FeatureSpec.from_json(document)


def test_frozen():
    with pytest.raises(AttributeError):
        spec().sensor = "lidar"  # type: ignore[misc]


@pytest.mark.parametrize(
    ("config", "changed"),
    [
        (KinematicsSensorConfig(), KinematicsSensorConfig(position_noise_m=0.4)),
        (KinematicsSensorConfig(), KinematicsSensorConfig(latency_steps=1)),
        (LidarSensorConfig(beams=8), LidarSensorConfig(beams=8, range_m=50.0)),
        (
            OccupancyGridSensorConfig(cells=(4, 3)),
            OccupancyGridSensorConfig(cells=(4, 3), extent_m=(50.0, 15.0)),
        ),
    ],
)
def test_sensor_specs_are_equal_iff_the_settings_are(config, changed):
    spec_ = make_sensor(config).spec
    same = make_sensor(config.model_copy()).spec
    assert spec_ == same and spec_.fingerprint() == same.fingerprint()
    assert FeatureSpec.from_json(json.loads(json.dumps(spec_.to_json()))) == spec_
    assert spec_.sensor == config.type.value
    assert "type" not in dict(spec_.params)
    assert make_sensor(changed).spec != spec_
    assert make_sensor(changed).spec.fingerprint() != spec_.fingerprint()
