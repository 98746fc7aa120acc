"""ONNX students: onnxruntime makes the student's decisions, on recorded states and on synthetic ones."""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np
import pytest

from drive_il.cli.main import main
from drive_il.config_student import EnsembleVeto
from drive_il.learning.bc import train_student
from drive_il.learning.features import FeatureMap, featurize
from drive_il.learning.students import Student
from drive_il.recording.dataset import load_dataset
from drive_il.scenarios import load_scenario
from drive_il.sensors import make_sensor

from .conftest import random_labels, tiny_highway

pytest.importorskip("onnxruntime", reason="the ecosystem extra (pip install -e '.[ecosystem]')")
from drive_il.learning.onnx_export import OnnxStudent, export_onnx


@pytest.fixture(scope="module")
def trained(tmp_path_factory, collect) -> tuple[Student, Path]:
    """A small student with the default tracked lane slots and a safety head, trained on 3 expert episodes; its log."""
    folder = tmp_path_factory.mktemp("onnx")
    log = collect(folder, "highway", 3, 200020)
    scenario = tiny_highway(duration_s=30, epochs=3, hidden=(32, 32))
    student = train_student(load_dataset([log]), scenario=scenario, name="onnx-test").student
    assert student.feature_map is FeatureMap.TRACKED_LANE_SLOTS and student.safety_threshold is not None
    return student, log


def _onnx(student: Student, folder: Path) -> OnnxStudent:
    student.save(folder / "student")
    return OnnxStudent(export_onnx(folder / "student", folder / "student.onnx"), student)


def _driving_choices(student: Student, observations: np.ndarray, episode: np.ndarray) -> np.ndarray:
    """The student's own decisions, state after state, memory reset at each episode's first state."""
    choices = []
    for k, obs in enumerate(observations):
        if k == 0 or episode[k] != episode[k - 1]:
            student.reset(seed=0)
        choices.append(int(student.act(obs)))
    return np.asarray(choices)


def _agrees(student: Student, runtime: OnnxStudent, obs: np.ndarray, prev: np.ndarray) -> np.ndarray:
    """onnxruntime's actions; asserts they are the batch decisions and its logits the student's (to 1e-5)."""
    action, outputs = runtime.run(obs, prev)
    assert np.array_equal(action, student.decisions(obs, prev))
    expected = student._mlp(featurize(obs, student.feature_map, prev))
    np.testing.assert_allclose(outputs, expected, rtol=1e-5, atol=1e-5)
    return action


def _synthetic(rng: np.random.Generator, n: int) -> np.ndarray:
    """Kinematics arrays ``(n, 6, 5)`` with cars everywhere around the ego, some on band edges (dy = +-2 m, +-6 m)."""
    obs = np.zeros((n, 6, 5), np.float32)
    obs[:, 0] = np.stack([rng.integers(0, 3, n), rng.uniform(15, 35, n), rng.normal(0, 0.5, n),
                          rng.normal(0, 0.05, n), rng.integers(0, 3, n)], axis=1)  # fmt: skip
    present = rng.random((n, 5)) < 0.8
    dy = rng.choice([-8.0, -6.0, -4.0, -2.0, 0.0, 2.0, 4.0, 6.0, 8.0], (n, 5)) + rng.normal(0, 1, (n, 5)) * (
        rng.random((n, 5)) < 0.6
    )
    cars = np.stack(
        [
            np.ones((n, 5)),
            rng.uniform(-60, 60, (n, 5)),
            dy,
            rng.normal(0, 5, (n, 5)),
            rng.normal(0, 0.5, (n, 5)),
        ],
        axis=-1,
    )
    obs[:, 1:] = np.where(present[..., None], cars, 0.0)
    obs[rng.random(n) < 0.05, 1, 1] = 0.0  # a car level with the ego: behind, by the kernel's dx <= 0
    return obs


def test_onnx_makes_the_student_s_decisions_on_recorded_and_synthetic_states(trained, tmp_path):
    student, log = trained
    _agrees_everywhere(student, load_dataset([log]), tmp_path, np.random.default_rng(0), 5000)


def _agrees_everywhere(student: Student, data, folder: Path, rng: np.random.Generator, n: int) -> None:
    """ONNX agrees with the batch path on the recorded states and ``n`` synthetic ones, and the driving C
    kernel makes the same decisions state after state."""
    runtime = _onnx(student, folder)
    order = np.lexsort((data.step, data.episode))
    obs, prev = data.observations[order], data.history[order]
    action = _agrees(student, runtime, obs, prev)
    assert np.array_equal(action, _driving_choices(student, obs, data.episode[order]))
    synthetic = _synthetic(rng, n)
    _agrees(student, runtime, synthetic, np.stack([synthetic[rng.permutation(n)] for _ in range(2)], axis=1))


@pytest.mark.parametrize("threshold", [0.02, 0.5])
def test_the_veto_and_the_plain_lane_slots_are_the_student_s(trained, tmp_path, threshold):
    """Other thresholds (some or every action vetoed) and lane slots without the hold, on the same weights."""
    student, _ = trained
    rng = np.random.default_rng(1)
    obs = _synthetic(rng, 3000)
    for variant in (dataclasses.replace(student, safety_threshold=threshold),
                    dataclasses.replace(student, feature_map=FeatureMap.LANE_SLOTS, safety_threshold=threshold)):  # fmt: skip
        runtime = _onnx(variant, tmp_path / variant.feature_map.value / str(threshold))
        action = _agrees(variant, runtime, obs, obs[::-1])
        logits = variant.forward(obs, obs[::-1])
        assert (action != logits.argmax(axis=1)).any()  # the veto changed some decisions


@pytest.mark.parametrize(
    ("features", "ensemble"),
    [
        (FeatureMap.HELD_WIDE_SLOTS, 1),
        (FeatureMap.HELD2_LANE_SLOTS, 1),
        (FeatureMap.HELD_LANE_SLOTS, 3),
        (FeatureMap.ALIGNED_LANE_SLOTS, 1),
        (FeatureMap.TRACKED_LANE_SLOTS, 1),
    ],
)
def test_wide_twice_held_and_ensemble_students_decide_the_same_in_c_and_through_onnx(
    trained, tmp_path, features, ensemble
):
    """Two lanes to each side with the lateral approach speed, slots held over two frames, an ensemble
    of three networks, slots aligned by the ego's lane change, and a tracker's slots: the numpy path, the C kernel
    and ONNX agree."""
    _, log = trained
    data = load_dataset([log])
    scenario = tiny_highway(duration_s=30, epochs=3, hidden=(32, 32))
    update = {"features": features, "ensemble": ensemble}
    scenario = scenario.model_copy(update={"student": scenario.student.model_copy(update=update)})
    student = train_student(data, scenario=scenario, name="variant").student
    assert student.feature_map is features and len(student.members) == ensemble
    _agrees_everywhere(student, data, tmp_path, np.random.default_rng(2), 3000)


@pytest.mark.parametrize("lane_change_threshold", [None, 0.05])
def test_an_ensemble_whose_most_cautious_member_vetoes_decides_the_same_in_c_and_through_onnx(
    trained, tmp_path, lane_change_threshold
):
    """``student.ensemble_veto: max`` (the members' highest collision logit), alone and with a stricter
    ``lane_change_threshold``, in numpy, C and ONNX; and it is not the mean's rule: some decisions differ."""
    _, log = trained
    data = load_dataset([log])
    scenario = tiny_highway(duration_s=30, epochs=3, hidden=(32, 32))
    update = {"ensemble": 3, "ensemble_veto": EnsembleVeto.MAX, "safety_threshold": 0.2,
              "lane_change_threshold": lane_change_threshold}  # fmt: skip
    scenario = scenario.model_copy(update={"student": scenario.student.model_copy(update=update)})
    student = train_student(data, scenario=scenario, name="cautious").student
    assert student.ensemble_veto is EnsembleVeto.MAX and len(student.members) == 3
    assert student.lane_change_threshold == lane_change_threshold
    _agrees_everywhere(student, data, tmp_path, np.random.default_rng(4), 3000)
    synthetic = _synthetic(np.random.default_rng(5), 3000)
    mean = dataclasses.replace(student, ensemble_veto=EnsembleVeto.MEAN)
    assert (mean.decisions(synthetic) != student.decisions(synthetic)).any()


def test_a_continuous_raw_student_drives_the_same_through_onnx(tmp_path):
    base = load_scenario("lane-keeping")
    scenario = base.model_copy(
        update={"student": base.student.model_copy(update={"epochs": 2, "hidden": (16, 16)})}
    )
    spec = make_sensor(scenario.sensor).spec
    student = train_student(random_labels(spec, np.random.default_rng(2), continuous=True), scenario=scenario,
                            name="steer").student  # fmt: skip
    assert student.feature_map is FeatureMap.RAW
    runtime = _onnx(student, tmp_path)
    obs = np.random.default_rng(3).normal(size=(500, *spec.shape)).astype(np.float32)
    action, _ = runtime.run(obs)
    expected = np.array([[a.acceleration_mps2, a.steering_rad] for a in map(student.act, obs)])
    # float32 tanh and matrix products round differently in onnxruntime: about 6e-7 m/s^2 / rad measured
    np.testing.assert_allclose(action, expected, rtol=0, atol=1e-5)
    runtime.reset(seed=0)
    decision = runtime.choose(obs[0])
    assert decision.action.steering_rad == pytest.approx(expected[0, 1], abs=1e-5)


def test_the_command_writes_the_file_and_without_onnx_says_so(trained, tmp_path, monkeypatch, capsys):
    student, _ = trained
    student.save(tmp_path / "s")
    assert main(["export", "onnx", str(tmp_path / "s"), "--out", str(tmp_path / "s.onnx")]) == 0
    assert (tmp_path / "s.onnx").stat().st_size > 0 and "as ONNX" in capsys.readouterr().out
    monkeypatch.setitem(sys.modules, "onnxruntime", None)
    assert main(["export", "onnx", str(tmp_path / "s"), "--out", str(tmp_path / "t.onnx")]) == 2
    assert (
        capsys.readouterr().err.strip()
        == "ONNX export needs onnx and onnxruntime (pip install -e '.[ecosystem]')"
    )


@pytest.mark.slow
def test_onnx_makes_the_student_s_decisions_on_1000_recorded_states(trained, tmp_path, collect):
    """1,020 states of 34 autopilot episodes (validation seeds): every action the student's, batch and driving."""
    student, _ = trained
    data = load_dataset([collect(tmp_path, "highway", 34, 200100, policy="autopilot")], labelled_only=False)
    assert len(data) >= 1000
    order = np.lexsort((data.step, data.episode))
    obs, prev = data.observations[order], data.history[order]
    action = _agrees(student, _onnx(student, tmp_path), obs, prev)
    assert np.array_equal(action, _driving_choices(student, obs, data.episode[order]))
