"""Scenario parsing and validation: every shipped file is valid, every broken one names its problem."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from drive_il.config import KinematicsSensorConfig, LidarSensorConfig, Scenario, parse_scenario
from drive_il.errors import ConfigError
from drive_il.scenarios import load_scenario
from drive_il.sim.actions import ActionSpace


def _base() -> dict:
    return yaml.safe_load((Path(__file__).parent.parent / "scenarios" / "highway.yaml").read_text())


def _problems(document: dict | str) -> list[str]:
    text = document if isinstance(document, str) else yaml.safe_dump(document)
    with pytest.raises(ConfigError) as info:
        parse_scenario(text, source="s.yaml")
    return [str(p) for p in info.value.problems]


def test_default_scenario_matches_its_promise():
    s = load_scenario("highway")
    assert (s.road.lanes, s.road.vehicles, s.road.duration_s) == (3, 20, 30)
    assert s.action.space is ActionSpace.DISCRETE_META
    assert isinstance(s.sensor, KinematicsSensorConfig) and s.sensor.vehicles == 5 and s.sensor.range_m == 60
    dense = load_scenario("highway-dense")
    assert (dense.road.lanes, dense.road.vehicles, dense.road.duration_s) == (4, 50, 40)


def test_models_are_frozen():
    s = load_scenario("highway")
    with pytest.raises(Exception):  # noqa: B017  (pydantic raises its own ValidationError)
        s.road.lanes = 5  # type: ignore[misc]


def test_content_hash_changes_with_content():
    doc = _base()
    a = parse_scenario(yaml.safe_dump(doc), source="a")
    doc["road"]["vehicles"] = 21
    b = parse_scenario(yaml.safe_dump(doc), source="b")
    assert a.content_hash() != b.content_hash()


def test_unknown_key_did_you_mean():
    doc = _base()
    doc["road"]["lanez"] = doc["road"].pop("lanes")
    assert _problems(doc) == ["s.yaml: road.lanez: unknown key (did you mean 'lanes'?)"]


def test_unknown_top_level_key():
    doc = _base() | {"sensr": {}}
    assert _problems(doc) == ["s.yaml: sensr: unknown key (did you mean 'sensor'?)"]


def test_unknown_sensor_field_is_checked_against_its_sensor_type():
    doc = _base()
    doc["sensor"] = {"type": "lidar", "beam": 8}
    assert _problems(doc) == ["s.yaml: sensor.beam: unknown key (did you mean 'beams'?)"]


def test_sensor_types_parse():
    doc = _base()
    doc["sensor"] = {"type": "lidar", "beams": 16}
    s = parse_scenario(yaml.safe_dump(doc), source="s")
    assert isinstance(s.sensor, LidarSensorConfig) and s.sensor.beams == 16


def test_unknown_sensor_type():
    doc = _base()
    doc["sensor"] = {"type": "radar"}
    (problem,) = _problems(doc)
    assert problem.startswith("s.yaml: sensor: unknown sensor type 'radar'")


def test_unknown_backend():
    (problem,) = _problems(_base() | {"backend": "carla"})
    assert problem == "s.yaml: backend: 'carla' is not one of: 'highway' or 'sumo'"


def test_wrong_type():
    doc = _base()
    doc["road"]["lanes"] = "three"
    (problem,) = _problems(doc)
    assert problem.startswith("s.yaml: road.lanes: ") and "integer" in problem


def test_negative_duration():
    doc = _base()
    doc["road"]["duration_s"] = -5
    assert _problems(doc) == ["s.yaml: road.duration_s: Input should be greater than 0"]


def test_overlapping_seeds():
    doc = _base()
    doc["seeds"]["eval"] = {"start": 5, "count": 10}
    (problem,) = _problems(doc)
    assert problem == "s.yaml: seeds: train seeds [0, 10000) overlap eval seeds [5, 15)"


def test_frequencies_must_divide():
    doc = _base()
    doc["road"]["decision_hz"] = 2
    (problem,) = _problems(doc)
    assert "must be a multiple of decision_hz" in problem


def test_target_speeds_only_for_discrete():
    doc = _base()
    doc["action"] = {"space": "continuous", "target_speeds_mps": [20, 30]}
    (problem,) = _problems(doc)
    assert "applies only to space: discrete_meta" in problem


def test_missing_field():
    doc = _base()
    del doc["seeds"]
    assert _problems(doc) == ["s.yaml: seeds: required field is missing"]


def test_several_problems_are_all_reported():
    doc = _base()
    doc["road"]["lanez"] = 3
    doc["backend"] = "carla"
    assert len(_problems(doc)) == 2


def test_empty_and_not_yaml_and_not_a_mapping():
    assert _problems("") == ["s.yaml: file is empty"]
    (problem,) = _problems("a: [1, 2\nb: 3\n")
    assert problem.startswith("s.yaml: invalid YAML: line 2")
    assert _problems("- 1\n- 2\n") == ["s.yaml: expected a mapping of scenario fields, got a list"]


def test_yaml_is_loaded_safely():
    (problem,) = _problems("!!python/object/apply:os.system ['echo pwned']\n")
    assert "invalid YAML" in problem


def test_seed_ranges():
    s: Scenario = load_scenario("highway")
    start = s.seeds.eval.start
    assert s.seeds.eval.seeds(3) == [start, start + 1, start + 2] and start >= 100000
    assert not set(s.seeds.train.seeds()) & set(s.seeds.eval.seeds())


def test_expert_budget_is_typed_and_checked():
    doc = _base()
    doc["expert"]["budget"]["dept"] = 2
    assert _problems(doc) == ["s.yaml: expert.budget.dept: unknown key (did you mean 'depth'?)"]
    doc = _base()
    doc["expert"]["budget"]["step_s"] = 2
    doc["expert"]["budget"]["horizon_s"] = 1
    (problem,) = _problems(doc)
    assert "step_s (2.0) must not exceed horizon_s (1.0)" in problem
    assert load_scenario("highway").expert.budget.steps == 32


def test_final_evaluations_cannot_be_fewer_than_every_policys():
    import pydantic

    from drive_il.config import DAggerConfig

    assert DAggerConfig(eval_episodes=50).final_episodes == 50
    assert DAggerConfig(eval_episodes=50, final_eval_episodes=200).final_episodes == 200
    with pytest.raises(
        pydantic.ValidationError, match=r"final_eval_episodes \(20\) must be at least eval_episodes \(50\)"
    ):
        DAggerConfig(eval_episodes=50, final_eval_episodes=20)


def test_lane_slot_features_need_the_kinematics_object_list():
    doc = _base()
    doc["sensor"] = {"type": "lidar", "beams": 16}
    doc["student"] = {"features": "held_wide_lane_slots"}
    (problem,) = _problems(doc)
    assert (
        "student.features: held_wide_lane_slots reads the kinematics object list, not a lidar sensor"
        in problem
    )
    doc["student"] = {"features": "raw"}
    assert parse_scenario(yaml.safe_dump(doc), source="s.yaml").student.features.value == "raw"
    doc = _base()
    doc["student"] = {"features": "held_wyde_lane_slots"}
    (problem,) = _problems(doc)
    assert "student.features" in problem and "held_wide_lane_slots" in problem


def test_a_tracked_student_needs_one_decision_a_second():
    doc = _base()
    doc["student"] = {"features": "tracked_lane_slots"}
    assert parse_scenario(yaml.safe_dump(doc), source="s.yaml").student.features.value == "tracked_lane_slots"
    doc["road"]["decision_hz"] = 5
    (problem,) = _problems(doc)
    assert "tracked_lane_slots predicts each car over one second between decisions" in problem
    assert "decides at 5 Hz" in problem
