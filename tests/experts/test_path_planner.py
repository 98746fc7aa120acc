"""The paths-frame planner on a synthetic curve, and the expert on the real roundabout and intersection."""

from __future__ import annotations

import numpy as np
import pytest

from drive_il.config import ExpertConfig, PlanningFrame
from drive_il.experts.expert import Expert
from drive_il.experts.path_planner import PathPlanner
from drive_il.experts.planner import Planner
from drive_il.scenarios import load_scenario
from drive_il.sim.actions import MetaAction
from drive_il.sim.factory import make_backend
from drive_il.sim.world import EGO_INDEX

from .curved import RADIUS_M, OnLane, ring, world_on

SPEEDS = np.array([0.0, 8.0, 16.0])


def _planner() -> PathPlanner:
    return PathPlanner(config=ExpertConfig(frame=PlanningFrame.PATHS), decision_dt_s=1.0)


def test_the_expert_plans_in_the_frame_its_config_names():
    scenario = load_scenario("roundabout")
    assert type(Expert.for_scenario(scenario).planner) is PathPlanner
    assert type(Expert.for_scenario(load_scenario("highway")).planner) is Planner


def test_a_stopped_vehicle_ahead_round_the_curve_makes_it_stop_short_along_the_curve():
    lanes = ring()
    ahead = 0.25 * np.pi * RADIUS_M + 25.0  # 48.6 m on: round the bend, out of a straight frame's lanes
    world = world_on(lanes, [OnLane(0, 10.0, 12.0), OnLane(0, 10.0 + ahead, 0.0, idm=False)])
    plan = _planner().plan(world, target_speeds=SPEEDS)
    assert not plan.predicted_collision
    # the path stays on the circle (a curved plan in the world frame) and stops short of the car
    radius = np.linalg.norm(plan.path_m, axis=1)
    np.testing.assert_allclose(radius, RADIUS_M, atol=0.1)
    travelled = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(plan.path_m, axis=0), axis=1))])
    assert travelled[-1] < ahead - 5.0
    assert plan.speed_mps[-1] < 1.0


def test_on_an_empty_curve_it_keeps_to_the_top_speed_along_the_lane():
    world = world_on(ring(), [OnLane(0, 10.0, 16.0)])
    plan = _planner().plan(world, target_speeds=SPEEDS)
    assert plan.sequence[0] is MetaAction.IDLE
    assert plan.speed_mps[-1] == pytest.approx(16.0, abs=0.5)
    np.testing.assert_allclose(np.linalg.norm(plan.path_m, axis=1), RADIUS_M, atol=0.1)


@pytest.mark.parametrize("name", ["roundabout", "intersection"])
def test_a_few_real_steps_of_the_expert(name):
    scenario = load_scenario(name)
    expert = Expert.for_scenario(scenario)
    seed = int(scenario.seeds.validation.seeds(1)[0])
    with make_backend(scenario) as backend:
        world = backend.reset(seed)
        expert.reset(seed=seed)
        for _ in range(4):
            decision = expert.decide(world)
            plan = decision.label.plan
            assert plan.path_m.shape == (scenario.expert.budget.steps + 1, 2)
            # the plan starts where the ego is, in the world frame
            assert np.linalg.norm(plan.path_m[0] - world.vehicles.position_m[EGO_INDEX]) < 0.5
            assert np.isfinite(plan.costs.total)
            result = backend.step(decision.action)
            world = result.world
            if result.done:
                break
