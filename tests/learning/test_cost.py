"""The task cost: known values on synthetic facts, the config's checks, real worlds' facts, the env's reward."""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import ValidationError

from drive_il.config import CostWeights, TaskCost
from drive_il.envs.env import DriveILEnv
from drive_il.experts.costs import TASK_TERMS, task_weight
from drive_il.learning.cost import horizon_cost, step_costs, task_terms
from drive_il.rollout.episode import EgoTrace
from drive_il.scenarios import load_scenario


def _terms(cost: TaskCost | None = None, **facts):
    base = dict(
        time_s=np.array([0.0, 1.0, 2.0]),
        speed_mps=np.array([30.0, 30.0, 30.0]),
        gap_ahead_m=np.full(3, np.inf),
        lane_offset=np.zeros(3),
        lane_segment=np.zeros(3, int),
        lane_index=np.ones(3, int),
    )
    return task_terms(**(base | facts), cost=cost or TaskCost(), desired_speed_mps=30.0)


def test_free_driving_at_the_desired_speed_costs_nothing():
    terms = _terms()
    np.testing.assert_array_equal(terms.costs(TaskCost()), [0.0, 0.0])


def test_each_term_has_its_known_value():
    # 30 -> 24 -> 24 m/s: progress 0.2 both steps, comfort (6/3)^2 = 4 capped at 1 then 0
    slow = _terms(speed_mps=np.array([30.0, 24.0, 24.0]))
    np.testing.assert_allclose(slow.progress, [0.2, 0.2])
    np.testing.assert_allclose(slow.comfort, [1.0, 0.0])
    # 24 m/s needs 3 + 24 = 27 m; a 13.5 m gap is half short: (1/2)^2; none ahead: 0
    gap = _terms(speed_mps=np.full(3, 24.0), gap_ahead_m=np.array([50.0, 13.5, np.inf]))
    np.testing.assert_allclose(gap.headway, [0.25, 0.0])
    # lane 1 -> 0 in the same segment is a change; a new segment with a new index is the road going on
    lanes = _terms(lane_index=np.array([1, 0, 2]), lane_segment=np.array([0, 0, 1]))
    np.testing.assert_array_equal(lanes.lane_change, [1.0, 0.0])
    offset = _terms(lane_offset=np.array([0.0, 0.5, -2.0]))
    np.testing.assert_allclose(offset.lane_offset, [0.25, 1.0])


def test_the_weighted_sum_is_over_the_collision_weight():
    cost = TaskCost(collision=100.0, progress=10.0, comfort=2.0)
    slow = _terms(cost, speed_mps=np.array([30.0, 24.0, 24.0]))
    np.testing.assert_allclose(slow.costs(cost), [(10 * 0.2 + 2 * 1.0) / 100, 10 * 0.2 / 100])


def test_a_step_costs_less_than_a_collision_whatever_the_facts():
    worst = _terms(speed_mps=np.array([30.0, 0.0, 0.0]), gap_ahead_m=np.zeros(3),
                   lane_index=np.array([0, 1, 0]), lane_offset=np.full(3, 5.0))  # fmt: skip
    assert (worst.costs(TaskCost()) < 1.0).all()
    assert horizon_cost(worst.costs(TaskCost()), collided=True, horizon_steps=4) == pytest.approx(
        worst.costs(TaskCost())[0] + 1 + 2
    )


def test_collision_must_outweigh_every_other_term_and_unknown_keys_are_errors():
    with pytest.raises(ValidationError, match="collision"):
        TaskCost(collision=5.0)
    with pytest.raises(ValidationError):
        TaskCost(speed=5.0)


def test_the_planner_weighs_its_task_terms_with_the_task_cost():
    cost, weights = TaskCost(progress=7.0, headway=3.0), CostWeights()
    assert task_weight("speed", weights, cost) == 7.0 and task_weight("headway", weights, cost) == 3.0
    assert task_weight("right_lane", weights, cost) == weights.right_lane
    assert set(TASK_TERMS.values()) <= set(TaskCost.model_fields)


def test_a_trace_of_real_worlds_is_priced_and_the_env_reward_is_its_negation():
    scenario = load_scenario("highway")
    env = DriveILEnv(scenario)
    try:
        env.reset(seed=200000)
        before = env._world
        _, reward, *_, info = env.step(1)  # IDLE
        trace = EgoTrace.start()
        trace.add(before)
        trace.add(env._world)
    finally:
        env.close()
    (expected,) = step_costs(trace, scenario)
    assert reward == pytest.approx(-expected) and 0.0 <= expected < 1.0
    assert "sim_reward" in info
