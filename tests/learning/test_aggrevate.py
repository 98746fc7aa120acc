"""AggreVaTe: advantages and cost-sensitive losses on synthetic arrays; roll-outs and logged costs on real highway-env."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from drive_il.config import AggreVaTeConfig, AggreVaTeLoss, Gate, TaskCost
from drive_il.errors import PolicyError
from drive_il.experts.expert import Expert
from drive_il.learning.aggrevate import (
    advantages,
    aggrevate_learner,
    cost_to_go,
    expected_advantage_loss,
    make_aggrevate,
    objective_for,
    soft_argmin_loss,
    soft_targets,
)
from drive_il.learning.cost import horizon_cost
from drive_il.learning.dagger import run_dagger
from drive_il.learning.students import StudentFiles
from drive_il.policies.registry import policy_factory
from drive_il.recording.dataset import load_dataset
from drive_il.recording.reader import iter_messages
from drive_il.recording.writer import Topic
from drive_il.rollout.collection import record_episodes
from drive_il.rollout.decision import Driver
from drive_il.scenarios import load_scenario
from drive_il.sim.factory import make_backend

from .conftest import first_state, random_student, tiny_highway


def test_a_collision_costs_its_step_and_every_step_left():
    assert horizon_cost(np.array([0.25, 0.5]), collided=True, horizon_steps=5) == pytest.approx(0.25 + 1 + 3)
    assert horizon_cost(np.array([0.25, 0.5]), collided=False, horizon_steps=5) == pytest.approx(0.75)
    assert horizon_cost(np.array([0.25, 0.5]), collided=True, horizon_steps=1) == pytest.approx(0.25), (
        "after H"
    )


def test_advantages_are_relative_to_the_expert_action_and_fall_back_to_scaled_01():
    costs = np.array([[3.0, 1.0, 2.0, 5.0, 4.0], [np.nan] * 5])
    adv = advantages(costs, np.array([2, 1]), fallback=8.0)
    np.testing.assert_allclose(adv[0], [1.0, -1.0, 0.0, 3.0, 2.0])
    np.testing.assert_allclose(adv[1], [8.0, 0.0, 8.0, 8.0, 8.0])


def test_soft_targets_prefer_cheap_actions():
    p = soft_targets(np.array([[0.0, 1.0, 5.0, 0.0, 2.0]]), temperature=0.5)
    assert p.sum() == pytest.approx(1.0)
    assert p[0, 0] == pytest.approx(p[0, 3]) and p[0, 0] > p[0, 1] > p[0, 4] > p[0, 2]


@pytest.mark.parametrize("loss, make", [
    (soft_argmin_loss, lambda adv: soft_targets(adv, temperature=0.5)),
    (expected_advantage_loss, lambda adv: -adv),
])  # fmt: skip
def test_gradient_descent_on_either_loss_picks_the_cheapest_action(loss, make):
    adv = np.array([[2.0, 0.0, 3.0, 1.0, 4.0]])
    logits = torch.zeros(1, 5, requires_grad=True)
    optimiser = torch.optim.SGD([logits], lr=1.0)
    targets, weights = torch.as_tensor(make(adv), dtype=torch.float32), torch.ones(1)
    for _ in range(200):
        optimiser.zero_grad()
        loss(logits, targets, weights).backward()
        optimiser.step()
    assert int(logits.argmax()) == 1


def test_objective_targets_have_the_best_action_as_argmax():
    class Fake:
        cost_to_go = np.array([[3.0, 1.0, 2.0, 5.0, 4.0]], np.float32)
        label_meta = np.array([2], np.int8)

    for loss in AggreVaTeLoss:
        targets = objective_for(AggreVaTeConfig(loss=loss)).targets(Fake())
        assert targets.shape == (1, 5) and int(targets.argmax()) == 1


def test_cost_to_go_leaves_the_live_simulator_untouched():
    scenario = load_scenario("highway")
    with make_backend(scenario) as backend:
        backend.reset(5)
        before = backend.world()
        costs, used = cost_to_go(backend, Expert.for_scenario(scenario), scenario, steps=3)
        after = backend.world()
    assert costs.shape == (5,) and ((costs >= 0) & (costs <= 3)).all()
    assert 5 <= used <= 15
    np.testing.assert_array_equal(before.vehicles.position_m, after.vehicles.position_m)


def test_roll_outs_price_the_scenario_s_task_cost():
    scenario = load_scenario("highway")
    bare = scenario.model_copy(
        update={"cost": TaskCost(progress=0.0, headway=0.0, comfort=0.0, lane_change=0.0)}
    )
    with make_backend(scenario) as backend:
        backend.reset(5)
        expert = Expert.for_scenario(scenario)
        full, _ = cost_to_go(backend, expert, scenario, steps=3)
        collisions_only, _ = cost_to_go(backend, expert, bare, steps=3)
    assert ((collisions_only == 0) | (collisions_only >= 1)).all(), "nothing but collisions is priced"
    free = collisions_only == 0
    assert free.any() and (full[free] > 0).all(), "below the desired speed, every roll-out pays progress"
    assert (full[free] < 3 * 9.1 / 1000 + 1e-9).all(), "at most the other weights' sum per step"


def test_continuous_scenarios_are_refused():
    with pytest.raises(PolicyError, match="aggrevate"):
        aggrevate_learner(load_scenario("highway-continuous"))


def test_aggrevate_logs_its_costs_and_counts_the_rollouts(tmp_path):
    scenario = tiny_highway(
        duration_s=5,
        dagger={"rounds": 1, "episodes_per_round": 1, "gate": Gate.NONE},
        aggrevate={"rollout_steps": 2, "query_every_steps": 2},
    )
    (chunk,) = record_episodes(scenario, policy_factory("expert"), [0, 1], tmp_path / "demos.mcap")
    result = run_dagger(scenario, out_dir=tmp_path, demos=[chunk.path], learner=aggrevate_learner(scenario))
    rounds = json.loads((tmp_path / "rounds.json").read_text())
    assert rounds[1]["rollout_steps"] == result.rounds[1].rollout_steps > 0
    data = load_dataset(sorted(tmp_path.glob("round_1_part*.mcap")))
    estimated = np.isfinite(data.cost_to_go).all(axis=1)
    assert estimated[data.step % 2 == 0].all() and not estimated[data.step % 2 == 1].any()
    topics = [
        m for _, _, m in iter_messages(sorted(tmp_path.glob("round_1_part*.mcap"))[0], [Topic.COST_TO_GO])
    ]
    assert len(topics) == estimated.sum() and topics[0].actions[0] == "LANE_LEFT"
    assert (
        json.loads((tmp_path / "policy_1" / "card.json").read_text())["objective"] == "aggrevate/soft-argmin"
    )
    assert np.isnan(load_dataset([chunk.path]).cost_to_go).all(), "demonstrations carry no cost-to-go"


def test_its_decisions_carry_the_cost_to_go_at_every_queried_step(tmp_path):
    scenario = tiny_highway(
        duration_s=5, dagger={"gate": Gate.NONE}, aggrevate={"rollout_steps": 2, "query_every_steps": 2}
    )
    driver = make_aggrevate(StudentFiles.read(random_student(scenario, tmp_path / "s")), 0.0, scenario)
    with first_state(scenario, 6) as (backend, vector):
        driver.reset(seed=6)
        queried, skipped = driver.decide((vector, backend)), driver.decide((vector, backend))
    estimate = queried.cost_to_go
    assert estimate.costs.shape == (5,) and np.isfinite(estimate.costs).all() and estimate.rollout_steps > 0
    assert skipped.cost_to_go is None, "every other step only"
    assert queried.driver is Driver.STUDENT and queried.label.plan is not None, "still DAgger's labels"
    assert driver.tally().rollout_steps == estimate.rollout_steps and driver.tally().steps == 2
