"""The planner ignores traffic it cannot meet within its horizon (what keeps SUMO's 100 vehicles cheap)."""

from __future__ import annotations

import numpy as np

from drive_il.config import ExpertConfig
from drive_il.experts.frame import lane_frame
from drive_il.experts.prediction import within_reach

from .conftest import Car, road_world
from .test_expert import discrete_expert

NEAR = [Car(40, 1, 22.0), Car(-30, 0, 28.0), Car(15, 2, 24.0, target_lane=1)]
FAR = [Car(2000, 1, 30.0), Car(-2000, 0, 30.0), Car(1500, 2, 0.0, idm=False)]


def test_far_vehicles_are_dropped_and_the_ego_stays_first():
    world = road_world(Car(0, 1, 25.0), [*NEAR, *FAR])
    frame = lane_frame(world, horizon_m=300.0)
    targets = frame.target_centre_m
    kept, idm, kept_targets = within_reach(
        frame, world.vehicles.idm, targets, top_speed_mps=30.0, config=ExpertConfig()
    )
    assert kept.x_m.shape == (1 + len(NEAR),)
    np.testing.assert_array_equal(kept.x_m, frame.x_m[: 1 + len(NEAR)])
    np.testing.assert_array_equal(
        idm.desired_speed_mps, world.vehicles.idm.desired_speed_mps[: 1 + len(NEAR)]
    )
    np.testing.assert_array_equal(kept_targets, targets[: 1 + len(NEAR)])


def test_a_fast_vehicle_far_behind_is_kept_when_it_can_catch_up():
    world = road_world(Car(0, 1, 20.0), [Car(-300, 1, 45.0, desired=45.0)])
    frame = lane_frame(world, horizon_m=300.0)
    kept, _, _ = within_reach(
        frame, world.vehicles.idm, frame.target_centre_m, top_speed_mps=30.0, config=ExpertConfig()
    )
    assert kept.x_m.shape == (2,), "45 m/s over 8 s closes 300 m: it must stay in the prediction"


def test_far_traffic_does_not_change_the_plan():
    near = discrete_expert().decide(road_world(Car(0, 1, 25.0), NEAR)).label.plan
    with_far = discrete_expert().decide(road_world(Car(0, 1, 25.0), [*NEAR, *FAR])).label.plan
    assert with_far.sequence == near.sequence
    assert with_far.costs.total == near.costs.total
    np.testing.assert_array_equal(with_far.path_m, near.path_m)
