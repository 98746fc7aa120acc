"""Behaviour cloning on synthetic data with a known labelling, and its losses on synthetic arrays."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import torch

from drive_il.config import ActionConfig, StudentConfig
from drive_il.learning.bc import (
    agreement,
    cross_entropy_loss,
    decisive_weights,
    safety_loss,
    squashed_gaussian_nll,
    train_student,
)
from drive_il.learning.veto import VetoFallback, veto
from drive_il.recording.dataset import Dataset
from drive_il.scenarios import load_scenario
from drive_il.sensors.spec import FeatureSpec
from drive_il.sim.actions import ActionSpace, MetaAction

SPEC = FeatureSpec(names=tuple(f"f{i}" for i in range(5)), units=("1",) * 5, shape=(5,), sensor="synthetic")


def synthetic(n: int, *, continuous: bool = False, seed: int = 0) -> Dataset:
    rng = np.random.default_rng(seed)
    obs = rng.normal(size=(n, 5)).astype(np.float32)
    meta = obs.argmax(axis=1).astype(np.int8)  # the known labelling: the largest feature names the action
    cont = np.stack([np.tanh(obs[:, 0]) * 4.0, np.tanh(obs[:, 1]) * 0.2], axis=1).astype(np.float32)
    return Dataset(
        observations=obs,
        label_meta=np.full(n, -1, np.int8) if continuous else meta,
        label_continuous=cont if continuous else np.full((n, 2), np.nan, np.float32),
        executed_meta=meta,
        executed_continuous=cont,
        expert_drove=np.ones(n, bool),
        weight=np.ones(n, np.float32),
        episode=np.arange(n) // 50,
        step=(np.arange(n) % 50).astype(np.int32),
        round=np.zeros(n, np.int32),
        seed=np.zeros(n, np.int64),
        spec=SPEC,
        action_space="continuous" if continuous else "discrete_meta",
        sources=(),
    )


def scenario(space: ActionSpace):
    s = load_scenario("highway")
    action = ActionConfig(space=space) if space is ActionSpace.CONTINUOUS else s.action
    student = StudentConfig(hidden=(32,), epochs=80, patience=20, learning_rate=1e-2)
    return s.model_copy(update={"action": action, "student": student})


def test_cross_entropy_is_the_negative_log_likelihood():
    logits = torch.tensor([[2.0, 0.0, 0.0], [0.0, 0.0, 3.0]])
    labels = torch.tensor([0, 2])
    expected = -(torch.log_softmax(logits, 1)[0, 0] + torch.log_softmax(logits, 1)[1, 2]) / 2
    assert cross_entropy_loss(logits, labels, torch.ones(2)) == pytest.approx(float(expected))
    weighted = cross_entropy_loss(logits, labels, torch.tensor([1.0, 0.0]))
    assert weighted == pytest.approx(float(-torch.log_softmax(logits, 1)[0, 0]))


def test_squashed_gaussian_is_minimised_at_the_true_pre_tanh_mean():
    target = torch.tensor([[0.5, -0.2]])
    z = torch.atanh(target)
    at = squashed_gaussian_nll(torch.cat([z, torch.zeros_like(z)], 1), target, torch.ones(1))
    off = squashed_gaussian_nll(torch.cat([z + 0.3, torch.zeros_like(z)], 1), target, torch.ones(1))
    assert at < off
    assert float(at) == pytest.approx(math.log(2 * math.pi), rel=1e-5), "2 dims x 0.5 log(2 pi)"


def test_agreement_is_the_zero_one_loss_complement():
    outputs = np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]])
    assert agreement(outputs, np.array([0, 1, 0]), ActionSpace.DISCRETE_META) == pytest.approx(2 / 3)


def test_bc_learns_a_known_discrete_labelling():
    result = train_student(synthetic(2000), scenario=scenario(ActionSpace.DISCRETE_META), name="bc")
    test = synthetic(500, seed=1)
    predictions = np.array([int(result.student.act(o)) for o in test.observations])
    assert (predictions == test.label_meta).mean() > 0.9
    assert result.curves["val_loss"][result.best_epoch] == min(result.curves["val_loss"])
    assert MetaAction(predictions[0])


def test_bc_learns_a_known_continuous_labelling():
    result = train_student(
        synthetic(2000, continuous=True), scenario=scenario(ActionSpace.CONTINUOUS), name="bc"
    )
    test = synthetic(300, continuous=True, seed=2)
    acc = np.array([result.student.act(o).acceleration_mps2 for o in test.observations])
    assert np.corrcoef(acc, test.label_continuous[:, 0])[0, 1] > 0.9


def test_refit_trains_on_every_episode_for_the_epochs_the_held_out_ones_chose():
    data, s = synthetic(1000), scenario(ActionSpace.DISCRETE_META)
    plain = train_student(data, scenario=s, name="bc")
    refit_scenario = s.model_copy(update={"student": s.student.model_copy(update={"refit": True})})
    refit = train_student(data, scenario=refit_scenario, name="bc")
    again = train_student(data, scenario=refit_scenario, name="bc")
    training = refit.student.card["training"]
    assert training["refit_on_every_episode"] and training["samples"] == 1000 == len(data)
    assert plain.student.card["training"]["samples"] == 800, "20% of the episodes held out"
    assert refit.best_epoch == plain.best_epoch and refit.curves == plain.curves, (
        "the epoch count is chosen once"
    )
    first, other = refit.student.members[0], plain.student.members[0]
    assert first.normalizer.mean.tolist() != other.normalizer.mean.tolist(), "normalised over every episode"
    assert not np.allclose(refit.student.forward(data.observations), plain.student.forward(data.observations))
    np.testing.assert_array_equal(
        refit.student.forward(data.observations), again.student.forward(data.observations)
    )
    test = synthetic(500, seed=1)
    assert (refit.student.decisions(test.observations) == test.label_meta).mean() > 0.9
    ensemble = refit_scenario.student.model_copy(update={"ensemble": 2})
    members = train_student(data, scenario=refit_scenario.model_copy(update={"student": ensemble}), name="bc")
    assert [m["refit_on_every_episode"] for m in members.student.card["members"]] == [True, True]
    assert members.train_samples == 1000
    one_episode = synthetic(50)
    alone = train_student(one_episode, scenario=refit_scenario, name="bc").student.card["training"]
    assert not alone["refit_on_every_episode"] and alone["samples"] == 50, (
        "nothing held out: nothing to refit"
    )


def test_validation_split_is_by_episode():
    data = synthetic(1000)
    train, val = data.split_by_episode(0.2, np.random.default_rng(0))
    assert not set(train.episodes) & set(val.episodes) and len(val.episodes) == 4


def test_safety_loss_skips_unknown_flags():
    risk = torch.tensor([[5.0, -5.0], [0.0, 0.0]])
    flags = torch.tensor([[1.0, -1.0], [-1.0, -1.0]])
    loss = safety_loss(risk, flags, torch.ones(2))
    expected = torch.nn.functional.binary_cross_entropy_with_logits(torch.tensor(5.0), torch.tensor(1.0))
    assert float(loss) == pytest.approx(float(expected)), "only the one known flag counts"


def test_veto_takes_the_best_allowed_action_or_the_least_risky():
    logits = np.array([[3.0, 2.0, 1.0, 0.0, -1.0]] * 2)
    choices = veto(
        logits, np.array([[2.0, -3.0, -3.0, -3.0, -3.0], [2.0, 1.0, 0.5, 3.0, 4.0]]), threshold=0.2
    )
    assert choices[0] == 1
    assert choices[1] == 2
    per_action = veto(
        logits[:1], np.array([[-1.0, -1.0, -3.0, -3.0, -3.0]]), threshold=[0.5, 0.2, 0.2, 0.2, 0.2]
    )
    assert per_action[0] == 0, "LANE_LEFT's own limit (0.5) lets its risk (p 0.27) through"
    risk = np.array([[2.0, -3.0, -3.0, -3.0, -3.0], [2.0, 1.0, 0.5, 3.0, 4.0]])
    policy = veto(logits, risk, threshold=0.2, when_all_vetoed=VetoFallback.POLICY)
    assert policy.tolist() == [1, 0], (
        "with a safe way out the same; all vetoed: the best logit, not the least risky"
    )


def test_the_safety_head_learns_a_known_collision_labelling_and_vetoes():
    data = synthetic(2000)
    flags = np.zeros((len(data), 5), np.int8)
    flags[:, 0] = data.observations[:, 0] > 0  # action 0 "collides" whenever feature 0 is positive
    data = replace(data, label_collides=flags)
    result = train_student(data, scenario=scenario(ActionSpace.DISCRETE_META), name="safe")
    student = result.student
    assert student.safety_threshold is not None and result.curves["val_safety_accuracy"][-1] > 0.9
    test = synthetic(300, seed=3)
    actions = np.array([int(student.act(o)) for o in test.observations])
    assert not (actions == 0).any(), "action 0 is the argmax only where feature 0 is largest, hence positive"
    np.testing.assert_array_equal(student.decisions(test.observations), actions), "batch decides as it drives"
    plain = replace(data, label_collides=np.full_like(flags, -1))
    assert (
        train_student(plain, scenario=scenario(ActionSpace.DISCRETE_META), name="p").student.safety_threshold
        is None
    )


def test_decisive_states_weigh_more_and_unjudged_ones_do_not():
    data = synthetic(4)
    flags = np.array([[1, 0, 0, 0, 0], [1, 1, 1, 1, 1], [0, 0, 0, 0, 0], [-1, -1, -1, -1, -1]], np.int8)
    data = replace(data, label_collides=flags, weight=np.array([1.0, 1.0, 1.0, 0.5], np.float32))
    np.testing.assert_allclose(decisive_weights(data, 2.0), [3.0, 1.0, 1.0, 0.5])
    np.testing.assert_allclose(decisive_weights(data, 0.0), data.weight)
