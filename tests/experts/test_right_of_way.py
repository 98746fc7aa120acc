"""Right of way on a synthetic crossing: highway-env's rule, and the planner that obeys it."""

from __future__ import annotations

import numpy as np

from drive_il.config import ExpertConfig, PlanningFrame, RightOfWay
from drive_il.experts.path_planner import PathPlanner
from drive_il.experts.paths import ChainSet, build_chain
from drive_il.experts.right_of_way import CONFLICT_TIMES_S, conflicts, regulated_speeds, yielding
from drive_il.sim.actions import MetaAction

from .curved import OnLane, crossing, world_on

SPEEDS = np.array([0.0, 4.5, 9.0])


def _constant_speed(lanes, cars):
    """Positions and headings ``(1, K, N, ...)`` of ``cars`` driving on at constant speed, and now."""
    chains = ChainSet.of([build_chain(lanes, (c.lane,)) for c in cars])
    s = np.array([c.s for c in cars]) + np.array([c.speed for c in cars]) * CONFLICT_TIMES_S[:, None]
    ahead, heading = chains.locate(s[None])
    now, now_heading = chains.locate(np.array([[c.s for c in cars]]))
    return ahead, heading, now, now_heading


def test_the_vehicle_on_the_lower_priority_lane_yields():
    lanes = crossing(main_priority=3, side_priority=1)
    cars = [OnLane(0, 90.0, 8.0), OnLane(1, 88.0, 8.0)]  # both 10-12 m from the crossing at 8 m/s
    ahead, heading, now, now_heading = _constant_speed(lanes, cars)
    conflict = conflicts(ahead, heading, np.full(2, 5.0), np.full(2, 2.0))
    assert conflict.tolist() == [[True]]
    priority = np.array([[3, 1]])
    who = yielding(conflict, priority, now, now_heading, np.ones(2, bool))
    assert who.tolist() == [[False, True]]
    # an ego that does not obey the rule is never the one marked
    assert yielding(conflict, priority[:, ::-1], now, now_heading, np.array([False, True])).tolist() == [
        [False, False]
    ]


def test_far_apart_paths_do_not_conflict_and_yielders_are_released_to_the_lane_limit():
    lanes = crossing()
    cars = [OnLane(0, 10.0, 8.0), OnLane(1, 60.0, 8.0)]  # 90 m and 40 m from the crossing
    ahead, heading, *_ = _constant_speed(lanes, cars)
    assert not conflicts(ahead, heading, np.full(2, 5.0), np.full(2, 2.0)).any()
    desired = regulated_speeds(
        np.array([7.0, 8.0, 0.0]),
        was_yielding=np.array([False, False, True]),
        now_yielding=np.array([False, True, False]),
        speed_limit_mps=np.full(3, 10.0),
    )
    assert desired.tolist() == [7.0, 0.0, 10.0]


def _planner() -> PathPlanner:
    config = ExpertConfig(frame=PlanningFrame.PATHS, right_of_way=RightOfWay.PRIORITY)
    return PathPlanner(config=config, decision_dt_s=1.0)


def test_the_ego_on_the_minor_road_lets_the_priority_vehicle_pass():
    lanes = crossing(main_priority=3, side_priority=1)
    # both 20 m short of the crossing at 9 m/s
    world = world_on(lanes, [OnLane(1, 80.0, 9.0), OnLane(0, 80.0, 9.0, desired=9.0)])
    plan = _planner().plan(world, target_speeds=SPEEDS)
    assert not plan.predicted_collision
    assert plan.sequence[0] is MetaAction.SLOWER
    _, collides = plan.judges(MetaAction.IDLE)
    assert collides, "going on at 9 m/s meets the vehicle that has priority in the crossing"


def test_the_ego_on_the_major_road_goes_on_and_the_minor_vehicle_is_predicted_to_yield():
    lanes = crossing(main_priority=3, side_priority=1)
    world = world_on(lanes, [OnLane(0, 86.0, 9.0), OnLane(1, 80.0, 9.0, desired=9.0)])
    plan = _planner().plan(world, target_speeds=SPEEDS)
    assert not plan.predicted_collision
    assert plan.sequence[0] in (MetaAction.IDLE, MetaAction.FASTER)
    assert plan.path_m[8, 0] > 0.0, "within 2 s the ego is through the crossing"
