"""The expert knows which lane its route needs: route deadlines in the lane frame, on hand-built worlds."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from sim.route_worlds import ego_world, exit_road, merge_road

from drive_il.experts.expert import Expert
from drive_il.experts.frame import lane_frame
from drive_il.experts.planner import Planner
from drive_il.scenarios import load_scenario
from drive_il.sim.actions import MetaAction
from drive_il.sim.factory import make_backend

from .test_expert import discrete_expert

EXIT_ROUTE = (0, 3, 10)
"""On :func:`exit_road`: 0->1:0, 1->2:0, then the ramp 2->x (what highway-env's route following gives)."""
ON_ROUTE = (0, 3, 7)
"""The same road, straight on to 2->3."""


def ends(world, horizon_m: float = 1000.0, change_m: float | None = 40.0) -> np.ndarray:
    return lane_frame(world, horizon_m=horizon_m, route_change_m=change_m).lane_ends_m


def test_lanes_beside_the_exit_end_where_the_ego_must_start_moving_over():
    lanes = exit_road()
    world = ego_world(lanes, 0, 100.0, route=EXIT_ROUTE)
    # One lane change per lane to the exit lane, 40 m of road each (route_change_m), before 1->2 ends at 500 m.
    np.testing.assert_array_equal(ends(world), [280.0, 320.0, 360.0])
    # Beyond the look-ahead a deadline is no end, as a physical end is not.
    np.testing.assert_array_equal(ends(world, horizon_m=300.0), [280.0, math.inf, math.inf])
    np.testing.assert_array_equal(ends(world, change_m=10.0), [370.0, 380.0, 390.0])


def test_on_the_exit_segment_the_exit_lane_leads_on_and_the_others_run_out():
    lanes = exit_road()
    world = ego_world(lanes, 5, 30.0, route=(5, 6, 10))  # 1->2:2, 30 m in
    # The exit lane itself goes on 200 m along the ramp: its physical end stays.
    np.testing.assert_array_equal(ends(world), [-50.0, -10.0, 30.0, 270.0])
    # Going straight on, the exit lane is the one to leave: where it stops following the route, less 40 m.
    straight_on = ego_world(lanes, 5, 30.0, route=(5, 8))
    np.testing.assert_array_equal(ends(straight_on), [570.0, 570.0, 570.0, 30.0])


def test_without_a_route_or_when_every_lane_leads_on_the_ends_are_the_physical_ones():
    lanes = exit_road()
    physical = ends(ego_world(lanes, 0, 100.0), change_m=None)
    np.testing.assert_array_equal(physical, [900.0, 900.0, 900.0])
    for world in (ego_world(lanes, 0, 100.0), ego_world(lanes, 0, 100.0, route=ON_ROUTE)):
        np.testing.assert_array_equal(ends(world), physical)
    np.testing.assert_array_equal(ends(ego_world(lanes, 0, 100.0, route=EXIT_ROUTE), change_m=None), physical)


def test_a_lane_that_physically_ends_keeps_its_own_end():
    # A merge: a->b's lane 2 (the acceleration lane) stops, lanes 0 and 1 go on to b->c.
    lanes = merge_road()
    for lane in (1, 2):
        world = ego_world(lanes, lane, 40.0, route=(lane, 4))
        np.testing.assert_array_equal(ends(world), [math.inf, math.inf, 60.0])


def test_the_expert_moves_towards_the_exit_only_when_its_route_needs_it():
    lanes = exit_road()
    expert = discrete_expert()
    exiting = expert.decide(ego_world(lanes, 5, 30.0, route=(5, 6, 10))).label.plan
    assert exiting.sequence[0] is MetaAction.LANE_RIGHT and exiting.target_lane == 3
    assert expert.decide(ego_world(lanes, 5, 30.0)).label.plan.sequence[0] is not MetaAction.LANE_RIGHT
    # Where every lane of the ego's segment leads on, the route changes no number of the plan.
    unknown = expert.decide(ego_world(lanes, 2, 300.0)).label.plan.arrays()
    known = expert.decide(ego_world(lanes, 2, 300.0, route=(2, 5, 9))).label.plan.arrays()
    for name, value in unknown.items():
        np.testing.assert_array_equal(known[name], value, err_msg=name)


@pytest.mark.parametrize("name", ["highway", "highway-dense", "merge", "highway-continuous", "roundabout"])
def test_on_the_other_shipped_scenarios_their_routes_change_no_plan(name):
    """Real highway-env worlds with their real routes: every plan is the plan of the same world without them."""
    scenario = load_scenario(name)
    expert = Expert.for_scenario(scenario)
    # the straight frame's plans (the roundabout's expert plans along the routes: expert.frame: paths)
    planner = Planner(config=scenario.expert, decision_dt_s=1.0 / scenario.timing.decision_hz)
    with make_backend(scenario) as backend:
        world = backend.reset(scenario.seeds.validation.start)
        for _ in range(6):
            assert world.routes and world.routes[0]
            speeds = expert.target_speeds if scenario.action.target_speeds_mps else expert.speed_grid
            known = planner.plan(world, target_speeds=speeds).arrays()
            unknown = planner.plan(dataclasses.replace(world, routes=()), target_speeds=speeds).arrays()
            for key, value in known.items():
                np.testing.assert_array_equal(unknown[key], value, err_msg=f"{name} t={world.time_s}: {key}")
            result = backend.step(expert.decide(world).action)
            if result.done:
                break
            world = result.world
