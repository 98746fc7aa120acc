"""Student folders: round trip, refusals, and a student that sees only its sensor."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from safetensors.numpy import load_file, save_file

from drive_il.config import KinematicsSensorConfig
from drive_il.errors import PolicyError
from drive_il.learning.bc import train_student
from drive_il.learning.students import Student
from drive_il.policies.registry import policy_factory
from drive_il.rollout.decision import Driver
from drive_il.rollout.runner import run_episodes
from drive_il.scenarios import load_scenario
from drive_il.sensors import make_sensor
from drive_il.sim.actions import MetaAction
from drive_il.sim.world import World

from .conftest import first_state, random_labels


def small_scenario(**student):
    scenario = load_scenario("highway")
    update = {"epochs": 3, "hidden": (16,), **student}
    return scenario.model_copy(update={"student": scenario.student.model_copy(update=update)})


@pytest.fixture(scope="module")
def student(tmp_path_factory) -> tuple[Student, Path]:
    spec = make_sensor(load_scenario("highway").sensor).spec
    result = train_student(random_labels(spec, np.random.default_rng(0)), scenario=small_scenario(), name="s")
    folder = result.save(tmp_path_factory.mktemp("student") / "s")
    return result.student, folder


def test_round_trip_gives_identical_decisions(student):
    original, folder = student
    loaded = Student.load(folder, scenario=load_scenario("highway"))
    x = np.random.default_rng(1).normal(size=(20, *original.spec.shape)).astype(np.float32)
    np.testing.assert_allclose(loaded.forward(x), original.forward(x), rtol=1e-6)
    card = json.loads((folder / "card.json").read_text())
    assert (
        card["sensor_spec"]["sensor"] == "kinematics"
        and card["training"]["sources"][0]["path"] == "synthetic"
    )
    data = random_labels(original.spec, np.random.default_rng(0))
    assert card["training"]["seeds"] == sorted({int(s) for s in data.seed}), (
        "the card says which episodes it saw"
    )
    assert card["training"]["network_seed"] == small_scenario().student.seed
    assert (folder / "weights.safetensors").read_bytes()[:8] != b"\x80\x04\x95", "not a pickle"


def test_driving_remembers_one_frame_like_the_batch_forward(student):
    original, _ = student
    frames = np.random.default_rng(2).normal(size=(5, *original.spec.shape)).astype(np.float32)
    frames[:, 1:, 0] = 1.0
    previous = np.concatenate([frames[:1], frames[:-1]])
    expected = original.forward(frames, previous).argmax(axis=1)
    original.reset(seed=0)
    assert [int(original.act(f)) for f in frames] == expected.tolist()
    original.reset(seed=0)
    assert int(original.act(frames[3])) == int(original.forward(frames[3:4]).argmax()), "reset forgets"


def test_a_driving_student_vetoes_like_its_batch_decisions(student):
    """act() (one sample, preallocated buffers, scalar veto) and decisions() (batch) are one policy."""
    original, _ = student
    data = random_labels(original.spec, np.random.default_rng(3), collides=True, present=True)
    safe = train_student(data, scenario=small_scenario(safety_threshold=0.5), name="safe").student
    assert safe.safety_threshold == 0.5
    frames = data.observations[:40]
    previous = np.concatenate([frames[:1], frames[:-1]])
    expected = safe.decisions(frames, previous)
    assert (expected != safe.forward(frames, previous).argmax(axis=1)).any(), "some decisions are vetoes"
    safe.reset(seed=0)
    actions = [safe.act(f) for f in frames]
    assert [int(a) for a in actions] == expected.tolist()
    assert all(type(a) is MetaAction and a is MetaAction(int(a)) for a in actions)


def test_a_different_sensor_is_refused(student):
    _, folder = student
    other = load_scenario("highway").model_copy(update={"sensor": KinematicsSensorConfig(vehicles=3)})
    with pytest.raises(PolicyError, match="trained for sensor kinematics"):
        Student.load(folder, scenario=other)


def test_a_different_action_space_is_refused(student):
    _, folder = student
    continuous = load_scenario("highway-continuous")
    with pytest.raises(PolicyError, match="trained for discrete_meta actions"):
        Student.load(folder, scenario=continuous)


def test_broken_folders_are_refused(tmp_path: Path, student):
    _, folder = student
    with pytest.raises(PolicyError, match="not a student folder"):
        Student.load(tmp_path)
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "weights.safetensors").write_bytes((folder / "weights.safetensors").read_bytes())
    (broken / "card.json").write_text("{not json")
    with pytest.raises(PolicyError, match="invalid JSON at line 1"):
        Student.load(broken)


def test_a_student_sees_only_its_sensor(student):
    original, folder = student
    with pytest.raises(TypeError):
        original.act(World.__new__(World))
    scenario = load_scenario("highway")
    (record,) = run_episodes(scenario, policy_factory(str(folder)), [100000])
    assert record.steps > 0 and np.isfinite(record.decision_ms).all()


def test_malformed_cards_and_mismatched_weights_are_refused(tmp_path: Path, student):
    _, folder = student
    for name, card in (("list", "[]"), ("version", '{"card_version": "1"}')):
        broken = tmp_path / name
        broken.mkdir()
        (broken / "weights.safetensors").write_bytes((folder / "weights.safetensors").read_bytes())
        (broken / "card.json").write_text(card)
        with pytest.raises(PolicyError, match="expected a JSON object with an integer card_version"):
            Student.load(broken)
    card = json.loads((folder / "card.json").read_text())
    card["architecture"]["hidden"] = [7]
    wrong = tmp_path / "wrong"
    wrong.mkdir()
    (wrong / "weights.safetensors").write_bytes((folder / "weights.safetensors").read_bytes())
    (wrong / "card.json").write_text(json.dumps(card))
    with pytest.raises(PolicyError, match="layer 0 has shape"):
        Student.load(wrong)


def _with_tensors(folder: Path, out: Path, change) -> Path:
    """A copy of the student in ``folder`` whose weights ``change`` rewrote (a dict of arrays in, one out)."""
    out.mkdir()
    (out / "card.json").write_bytes((folder / "card.json").read_bytes())
    save_file(change(load_file(str(folder / "weights.safetensors"))), str(out / "weights.safetensors"))
    return out


@pytest.mark.parametrize(
    "change, message",
    [
        (
            lambda t: t | {"norm.mean": np.zeros(3, np.float32)},
            r"norm.mean has shape \(3,\), the sensor gives 35 features",
        ),
        (
            lambda t: {k: v.astype(np.int64) for k, v in t.items()},
            "norm.mean is int64, drive-il students are float32",
        ),
        (
            lambda t: t | {"layer0.bias": t["layer0.bias"] * np.nan},
            "layer0.bias holds NaN or infinite values",
        ),
        (lambda t: t | {"norm.std": -t["norm.std"]}, "norm.std has values <= 0"),
    ],
)
def test_weights_a_student_cannot_drive_with_are_one_line(tmp_path: Path, student, change, message):
    _, folder = student
    broken = _with_tensors(folder, tmp_path / "broken", change)
    with pytest.raises(PolicyError, match=message) as info:
        Student.load(broken)
    assert len(str(info.value).splitlines()) == 1


def test_a_student_decides_alone_from_its_sensor_array(student):
    original, _ = student
    with first_state(load_scenario("highway"), 3) as (_, vector):
        original.reset(seed=3)
        decision = original.decide(vector)
        original.reset(seed=3)
        assert decision.action is original.act(vector)
    assert (decision.driver, decision.reason) == (Driver.STUDENT, "")
    assert decision.label is None and decision.cost_to_go is None, "nobody asked the expert"
    assert decision.decision_ms > 0


def test_the_batch_veto_compares_risk_in_float64_as_the_kernel_does(student):
    from .test_kernels import edge_risk

    original, _ = student
    strict = dataclasses.replace(original, safety_threshold=0.05)
    outputs = np.array([[0, 5, 1, 0, 0, -10, edge_risk(0.05), -10, -10, -10]], np.float32)
    assert strict._choice(outputs).tolist() == [2]


def test_a_max_veto_ensemble_drives_as_its_batch_and_its_card_keeps_the_rule(tmp_path):
    from drive_il.config_student import EnsembleVeto

    spec = make_sensor(load_scenario("highway").sensor).spec
    data = random_labels(spec, np.random.default_rng(0), collides=True)
    scenario = small_scenario(ensemble=3, ensemble_veto=EnsembleVeto.MAX, safety_threshold=0.3)
    ensemble = train_student(data, scenario=scenario, name="e").student
    x = np.random.default_rng(1).normal(size=(300, *spec.shape)).astype(np.float32)
    assert np.array_equal(_driven(ensemble, x), ensemble.decisions(x))
    mean = dataclasses.replace(ensemble, ensemble_veto=EnsembleVeto.MEAN)
    assert not np.array_equal(_driven(mean, x), _driven(ensemble, x)), "the C kernel applies the rule"
    folder = ensemble.save(tmp_path / "e")
    assert json.loads((folder / "card.json").read_text())["ensemble_veto"] == "max"
    loaded = Student.load(folder, scenario=load_scenario("highway"))
    assert loaded.ensemble_veto is EnsembleVeto.MAX
    np.testing.assert_array_equal(loaded.decisions(x), ensemble.decisions(x))
    card = json.loads((folder / "card.json").read_text()) | {"ensemble_veto": "most"}
    (folder / "card.json").write_text(json.dumps(card))
    with pytest.raises(
        PolicyError, match=r"card.json: malformed card \(ValueError: 'most' is not a valid EnsembleVeto\)"
    ):
        Student.load(folder)


def test_a_lane_change_threshold_vetoes_lane_changes_alone_in_c_as_in_numpy_and_survives_a_copy(tmp_path):
    import pickle

    from drive_il.learning.veto import LANE_CHANGES

    spec = make_sensor(load_scenario("highway").sensor).spec
    data = random_labels(spec, np.random.default_rng(0), collides=True)
    student = train_student(
        data, scenario=small_scenario(safety_threshold=0.4, lane_change_threshold=0.05), name="m"
    ).student
    assert student.veto_thresholds == tuple(0.05 if a in LANE_CHANGES else 0.4 for a in MetaAction)
    x = np.random.default_rng(1).normal(size=(300, *spec.shape)).astype(np.float32)
    driven = _driven(student, x)
    assert np.array_equal(driven, student.decisions(x))
    assert np.array_equal(_driven(pickle.loads(pickle.dumps(student)), x), driven), "a copy keeps the limits"
    for same in (0.4, 0.05):  # one threshold for all: not the per-action rule
        assert not np.array_equal(
            _driven(dataclasses.replace(student, lane_change_threshold=None, safety_threshold=same), x),
            driven,
        )
    folder = student.save(tmp_path / "m")
    assert json.loads((folder / "card.json").read_text())["lane_change_threshold"] == 0.05
    np.testing.assert_array_equal(_driven(Student.load(folder), x), driven)
    assert json.loads((folder / "card.json").read_text())["card_version"] == 2
    plain = dataclasses.replace(Student.load(folder), lane_change_threshold=None).save(tmp_path / "plain")
    card = json.loads((plain / "card.json").read_text())
    assert "lane_change_threshold" not in card and card["card_version"] == 1, (
        "not the loaded card's stale value"
    )
    assert Student.load(plain).lane_change_threshold is None
    np.testing.assert_array_equal(  # a numpy float threshold is one threshold, not a sequence
        _driven(
            dataclasses.replace(student, lane_change_threshold=None, safety_threshold=np.float32(0.4)), x
        ),
        _driven(dataclasses.replace(student, lane_change_threshold=None, safety_threshold=0.4), x),
    )
    card = json.loads((folder / "card.json").read_text()) | {"lane_change_threshold": 1.5}
    (folder / "card.json").write_text(json.dumps(card))
    with pytest.raises(
        PolicyError, match=r"malformed card \(ValueError: lane_change_threshold 1.5 is not in \(0, 1\)"
    ):
        Student.load(folder)


def test_an_ensemble_is_its_members_averaged_drives_as_its_batch_and_round_trips(tmp_path):
    """Three networks trained as the students of seeds 0, 1, 2 would be; its driving kernel, its batch path
    and its saved folder make the same decisions, and a single network's file keeps the old tensor names."""
    from drive_il.learning.veto import combine_members

    spec = make_sensor(load_scenario("highway").sensor).spec
    data = random_labels(spec, np.random.default_rng(0))
    ensemble = train_student(data, scenario=small_scenario(ensemble=3), name="e").student
    singles = [train_student(data, scenario=small_scenario(seed=s), name=f"s{s}").student for s in range(3)]
    assert len(ensemble.members) == 3
    for member, single in zip(ensemble.members, singles, strict=True):
        assert all(
            np.array_equal(w, v)
            for (w, _), (v, _) in zip(member.weights, single.members[0].weights, strict=True)
        )
    x = np.random.default_rng(1).normal(size=(200, *spec.shape)).astype(np.float32)
    heads = [s._mlp(_features(s, x)) for s in singles]
    np.testing.assert_allclose(ensemble.forward(x), combine_members(heads)[:, :5], rtol=1e-5, atol=1e-6)
    assert np.array_equal(_driven(ensemble, x), ensemble.decisions(x))
    folder = ensemble.save(tmp_path / "e")
    card = json.loads((folder / "card.json").read_text())
    assert card["architecture"]["members"] == 3 and len(card["members"]) == 3
    assert [m["network_seed"] for m in card["members"]] == [0, 1, 2]
    loaded = Student.load(folder, scenario=load_scenario("highway"))
    np.testing.assert_array_equal(loaded.decisions(x), ensemble.decisions(x))
    single_names = set(load_file(singles[0].save(tmp_path / "s0") / "weights.safetensors"))
    assert "layer0.weight" in single_names and not any(n.startswith("member") for n in single_names)


def _features(student: Student, x: np.ndarray) -> np.ndarray:
    from drive_il.learning.features import featurize

    return featurize(x, student.feature_map)


def _driven(student: Student, x: np.ndarray) -> np.ndarray:
    """The driving kernel's decisions, each state a fresh episode (the batch path's history is the state itself)."""
    out = []
    for obs in x:
        student.reset(seed=0)
        out.append(int(student.act(obs)))
    return np.array(out)


def test_an_ensemble_of_continuous_students_is_refused_at_load():
    from pydantic import ValidationError

    base = load_scenario("lane-keeping")
    with pytest.raises(ValidationError, match=r"student\.ensemble: 2 needs action\.space: discrete_meta"):
        base.model_validate({**base.model_dump(), "student": {**base.student.model_dump(), "ensemble": 2}})


def test_a_tracked_student_drives_like_its_training_features_on_a_real_log(tmp_path, collect):
    """Recorded sensor frames (noise, dropouts, the ego's lane changes): the C kernel's tracker and numpy's
    choose the same actions state after state; a 5 Hz scenario is refused in one line."""
    from drive_il.config import FeatureMap
    from drive_il.recording.dataset import load_dataset

    data = load_dataset([collect(tmp_path, "highway", 2, 200040)])
    result = train_student(
        data, scenario=small_scenario(features=FeatureMap.TRACKED_LANE_SLOTS), name="tracked"
    )
    folder = result.save(tmp_path / "tracked")
    tracked = Student.load(folder, scenario=load_scenario("highway"))
    assert tracked.feature_map is FeatureMap.TRACKED_LANE_SLOTS
    driving = []
    for k, obs in enumerate(data.observations):
        if k == 0 or data.episode[k] != data.episode[k - 1]:
            tracked.reset(seed=0)
        driving.append(int(tracked.act(obs)))
    assert driving == tracked.decisions(data.observations, data.history).tolist()
    fast = load_scenario("highway")
    fast = fast.model_copy(update={"road": fast.road.model_copy(update={"decision_hz": 5})})
    with pytest.raises(PolicyError, match="tracked_lane_slots predicts each car over one second"):
        Student.load(folder, scenario=fast)
