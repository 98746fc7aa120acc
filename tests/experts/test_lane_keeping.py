"""The lane-keeping scenario end to end on real highway-env: seeded starts, the pure-pursuit expert, steering only."""

from __future__ import annotations

import numpy as np
import pytest

from drive_il.config import ActionConfig
from drive_il.experts.factory import make_expert
from drive_il.experts.lane_keeping import LaneKeepingExpert
from drive_il.learning.cost import episode_cost, step_costs
from drive_il.policies.registry import policy_factory
from drive_il.rollout.episode import run_episode
from drive_il.scenarios import load_scenario
from drive_il.sim.actions import ContinuousAction
from drive_il.sim.factory import make_backend


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("lane-keeping")


def test_seeds_draw_the_start_and_repeat_it(scenario):
    with make_backend(scenario) as backend:
        a, b, again = (backend.reset(seed=s).vehicles for s in (200000, 200001, 200000))
    assert not np.array_equal(a.position_m, b.position_m)
    assert np.array_equal(a.position_m, again.position_m) and a.heading_rad == again.heading_rad


def test_the_expert_recovers_from_its_start_and_keeps_the_lane(scenario):
    expert = make_expert(scenario)
    assert isinstance(expert, LaneKeepingExpert)
    with make_backend(scenario) as backend:
        record = run_episode(backend, scenario, expert, 200002)
        world = backend.world()
    assert record.outcome.value == "time_limit" and record.steps == scenario.road.decisions_per_episode
    assert not record.offroad.any()
    assert abs(world.vehicles.lateral_offset_m[0]) < 0.3, "settled near the centre line by the end"
    assert episode_cost(record, scenario, horizon_steps=record.steps) < 1.0
    # the cost section prices a drift as highway-env's lane-keeping reward does: cost = 1 - reward
    np.testing.assert_allclose(step_costs(record, scenario), 1.0 - np.clip(record.reward, 0, 1), atol=1e-9)


def test_a_car_that_does_not_steer_drifts_off_and_costs_more(scenario):
    class Straight(LaneKeepingExpert):
        def choose(self, observation):
            decision = super().choose(observation)
            return type(decision)(action=ContinuousAction(0.0, 0.0), driver=decision.driver)

    with make_backend(scenario) as backend:
        steered = run_episode(backend, scenario, make_expert(scenario), 200003)
        straight = run_episode(backend, scenario, Straight(action=scenario.action), 200003)
    assert episode_cost(straight, scenario, horizon_steps=100) > 5 * episode_cost(
        steered, scenario, horizon_steps=100
    )


def test_the_autopilot_drives_lane_keeping(scenario):
    with make_backend(scenario) as backend:
        record = run_episode(backend, scenario, policy_factory("autopilot")(scenario), 200004)
    assert record.steps == scenario.road.decisions_per_episode


def test_longitudinal_false_is_for_continuous_actions_only():
    with pytest.raises(ValueError, match="only to space: continuous"):
        ActionConfig(space="discrete_meta", longitudinal=False)
