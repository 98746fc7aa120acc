"""The planner expert on hand-built worlds, and once closed-loop on the real highway-env."""

from __future__ import annotations

import numpy as np
import pytest

from drive_il.config import ActionConfig, ExpertConfig
from drive_il.experts.expert import Expert
from drive_il.policies.registry import policy_factory
from drive_il.rollout.decision import Driver
from drive_il.rollout.runner import run_episodes
from drive_il.scenarios import load_scenario
from drive_il.sim.actions import ActionSpace, ContinuousAction, MetaAction
from drive_il.sim.factory import make_backend

from .conftest import Car, road_world

LANE_CHANGES = {MetaAction.LANE_LEFT, MetaAction.LANE_RIGHT}


def discrete_expert() -> Expert:
    action = ActionConfig(space=ActionSpace.DISCRETE_META, target_speeds_mps=(20.0, 25.0, 30.0))
    return Expert(action=action, config=ExpertConfig(), decision_dt_s=1.0)


def continuous_expert() -> Expert:
    action = ActionConfig(space=ActionSpace.CONTINUOUS, steering_range_rad=(-0.3, 0.3))
    return Expert(action=action, config=ExpertConfig(), decision_dt_s=0.2)


def test_empty_road_accelerates_to_the_desired_speed():
    expert = discrete_expert()
    decision = expert.decide(road_world(Car(0, 1, 20.0), []))
    assert decision.action is MetaAction.FASTER
    plan = decision.label.plan
    assert plan.speed_mps[-1] == pytest.approx(30.0, abs=0.5), "the plan reaches the top target speed"
    assert not plan.predicted_collision


def test_stopped_vehicle_ahead_makes_it_leave_the_lane():
    expert = discrete_expert()
    world = road_world(Car(0, 1, 25.0), [Car(70, 1, 0.0, idm=False)])
    plan = expert.decide(world).label.plan
    assert not plan.predicted_collision
    # The chosen path is out of the obstacle's lane by the time it gets there.
    reach = np.argmax(plan.path_m[:, 0] >= 70 - 6)
    assert plan.path_m[:, 0].max() < 70 - 5 or abs(plan.path_m[reach, 1] - 4.0) > 2.5


def test_blocked_all_lanes_means_braking():
    expert = continuous_expert()
    world = road_world(Car(0, 1, 20.0), [Car(80, k, 0.0, idm=False) for k in range(3)])
    decision = expert.decide(world)
    assert isinstance(decision.action, ContinuousAction)
    assert decision.action.acceleration_mps2 < -2.0
    assert not decision.label.plan.predicted_collision
    assert decision.label.plan.speed_mps[-1] <= 5.5, "it plans to slow to a crawl before the blockage"


def test_occupied_adjacent_lanes_are_never_entered():
    expert = discrete_expert()
    slow_leader = Car(30, 1, 15.0, desired=15.0)
    beside = [Car(-1.0, 0, 25.0), Car(1.5, 2, 25.0)]
    action = expert.act(road_world(Car(0, 1, 25.0), [slow_leader, *beside]))
    assert action not in LANE_CHANGES


def test_cut_in_is_survived():
    expert = discrete_expert()
    # A slower car half a lane to the right, 15 m ahead, already steering into the ego's lane.
    cutter = Car(15, 2, 18.0, desired=18.0, target_lane=1, offset=-1.5)
    decision = expert.decide(road_world(Car(0, 1, 28.0), [cutter], ego_target_speed=30.0))
    assert decision.action in {MetaAction.SLOWER, MetaAction.LANE_LEFT}
    assert not decision.label.plan.predicted_collision


def test_mobil_cut_in_is_anticipated():
    """Nobody signals yet, but MOBIL makes the car behind a slow truck move into the ego's lane."""
    expert = discrete_expert()
    truck = Car(40, 0, 12.0, desired=12.0)
    car = Car(22, 0, 24.0, desired=28.0)  # in lane 0, gains by moving to lane 1 right in front of the ego
    decision = expert.decide(road_world(Car(0, 1, 30.0), [truck, car], ego_target_speed=30.0))
    assert decision.action is not MetaAction.FASTER
    assert not decision.label.plan.predicted_collision


def test_decisions_are_deterministic_given_the_world():
    world = road_world(Car(0, 1, 25.0), [Car(40, 1, 20.0), Car(10, 0, 24.0), Car(-20, 2, 27.0)])
    a, b = discrete_expert().decide(world), discrete_expert().decide(world)
    assert a.action is b.action
    np.testing.assert_array_equal(a.label.plan.path_m, b.label.plan.path_m)
    assert a.label.plan.costs == b.label.plan.costs


def test_plan_explains_itself():
    expert = discrete_expert()
    plan = expert.decide(road_world(Car(0, 1, 25.0), [Car(40, 1, 20.0)])).label.plan
    costs = plan.costs.as_dict()
    assert set(costs) >= {"collision", "headway", "speed", "comfort", "lane_change"}
    assert plan.costs.total == pytest.approx(sum(costs.values()))
    assert plan.candidates == 5 ** ExpertConfig().budget.depth
    assert plan.path_m.shape == (ExpertConfig().budget.steps + 1, 2)


def test_the_expert_reads_only_the_world():
    with pytest.raises(TypeError):
        discrete_expert().act(np.zeros((6, 5), np.float32))


def test_closed_loop_on_highway_env_is_safe_and_faster_than_the_autopilot():
    scenario = load_scenario("highway")
    seeds = scenario.seeds.eval.seeds(3)
    expert = run_episodes(scenario, policy_factory("expert"), seeds)
    autopilot = run_episodes(scenario, policy_factory("autopilot"), seeds)
    assert not any(r.collided for r in expert)
    assert (
        np.mean([r.speed_mps.mean() for r in expert]) > np.mean([r.speed_mps.mean() for r in autopilot]) + 2.0
    )


def test_on_highway_env_its_decision_labels_the_state_with_its_own_action_and_plan():
    scenario = load_scenario("highway")
    with make_backend(scenario) as backend:
        decision = Expert.for_scenario(scenario).decide(backend.reset(3))
    assert (decision.driver, decision.reason) == (Driver.EXPERT, "")
    assert decision.label.action is decision.action is decision.label.plan.sequence[0]
    assert len(decision.label.plan.action_collides) == len(MetaAction), "it judged every first action"
    assert decision.cost_to_go is None and decision.decision_ms > 0
