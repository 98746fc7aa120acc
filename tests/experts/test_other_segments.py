"""What the straight lane frame predicts for a vehicle on another segment that converges on the ego.

Issue 14's on-ramp collisions came from the SUMO ego's target lane (fixed in the SUMO backend), but
the diagnosis also showed this: on the ramp, the main road's vehicles are on other segments
(``lane_index`` -1) and the frame keeps each at its current lateral offset, ignoring its lateral
velocity, so a path that converges on the ego's (a ramp without an acceleration lane, a vehicle
crossing a junction) is predicted parallel. The fix belongs to the planner (the paths frame).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from drive_il.sim.actions import MetaAction
from drive_il.sim.world import Lane

from .conftest import Car, road_world
from .test_expert import discrete_expert


def converging_world():
    """The ego at 20 m/s in lane 1 (y = 4 m); a car 8 m to its right on a ramp lane heading into the
    ego's lane at 8 m/s sideways and 20 m/s forward: both reach (20, 4) after 1 s."""
    world = road_world(Car(0, 1, 20.0), [Car(0, 2, 20.0, idm=False, offset=4.0)])
    heading = -math.atan2(32.0, 80.0)
    ramp = Lane(
        id=len(world.lanes), key="ramp:0", segment="ramp", index_in_segment=0,
        centerline_m=np.array([[-50.0, 32.0], [30.0, 0.0]]), width_m=4.0, speed_limit_mps=30.0,
        length_m=math.hypot(80.0, 32.0),
    )  # fmt: skip
    v = world.vehicles
    speed = math.hypot(20.0, 8.0)
    vehicles = dataclasses.replace(
        v,
        heading_rad=np.array([0.0, heading]),
        speed_mps=np.array([20.0, speed]),
        lane_id=np.array([v.lane_id[0], ramp.id], np.int32),
        lane_longitudinal_m=np.array([0.0, math.hypot(50.0, 20.0)]),
        lateral_offset_m=np.zeros(2),
        lane_heading_rad=np.array([0.0, heading]),
        target_lane_id=np.array([v.target_lane_id[0], ramp.id], np.int32),
    )
    return dataclasses.replace(world, vehicles=vehicles, lanes=(*world.lanes, ramp))


def test_the_converging_car_is_where_the_world_says():
    world = converging_world()
    v = world.vehicles
    at_one_second = v.position_m[1] + v.velocity_mps[1] * 1.0
    assert at_one_second == pytest.approx(v.position_m[0] + v.velocity_mps[0] * 1.0), "they meet at t = 1 s"


@pytest.mark.xfail(
    strict=True,
    reason="planner: the straight frame predicts a vehicle on another segment (lane_index -1) at its "
    "current lateral offset, dropping its lateral speed, so a converging path looks parallel",
)
def test_keeping_lane_and_speed_into_a_converging_car_is_predicted_to_collide():
    plan = discrete_expert().decide(converging_world()).label.plan
    assert plan.judges(MetaAction.IDLE)[1], "IDLE drives into the converging car within the first second"
