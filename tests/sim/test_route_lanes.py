"""Which lanes lead where a route goes (pure logic on hand-built lanes), and the route events on worlds."""

from __future__ import annotations

import math

import pytest
from route_worlds import ego_world, exit_road, merge_road

from drive_il.sim.backend import EventKind
from drive_il.sim.route_lanes import RouteTracker, lane_needs, route_segments

ROUTE = ("0->1", "1->2", "2->x")
"""The exit road's route that leaves by the exit (3 lanes: ids 0-2, 3-6 with 6 the exit lane, 7-9, ramp 10)."""


def test_route_segments_are_in_order_and_each_once():
    lanes = exit_road()
    assert route_segments((0, 1, 4, 5, 6, 10), lanes) == ROUTE
    assert route_segments((), lanes) == ()


def test_lanes_need_one_change_per_lane_between_them_and_the_exit_lane():
    lanes = exit_road()
    needs = lane_needs(lanes, ROUTE, change_m=40.0)
    assert [needs[i].changes for i in range(7)] == [3, 2, 1, 3, 2, 1, 0]
    assert needs[10].leads_on and needs[6].leads_on and not needs[5].leads_on
    # The exit lane's neighbour must start over 40 m before 1->2 ends, the next one 80 m, ...
    assert [needs[i].leave_m for i in (5, 4, 3)] == [60.0, 20.0, -20.0]
    # ... and upstream on 0->1 the same deadlines, 400 m further from the lane's start.
    assert [needs[i].leave_m for i in (2, 1, 0)] == [460.0, 420.0, 380.0]
    assert needs[6].leave_m == math.inf
    # Lanes 0-2 follow the route (unchanged) to the end of 1->2, 500 m from the start of 0->1.
    assert [needs[i].reach_m for i in range(3)] == [500.0, 500.0, 500.0]
    assert needs[4].reach_m == 100.0 and needs[6].reach_m == math.inf


def test_a_route_that_goes_straight_on_needs_nothing():
    lanes = exit_road()
    needs = lane_needs(lanes, ("0->1", "1->2", "2->3"), change_m=40.0)
    assert all(needs[i].leads_on for i in range(6))
    assert not needs[6].leads_on, "the exit lane does not lead on to 2->3"
    assert needs[6].changes == 1 and needs[6].leave_m == 60.0


def test_a_route_no_lane_leads_to_is_unreachable_from_every_lane():
    lanes = exit_road()
    needs = lane_needs(lanes, ("0->1", "2->x"), change_m=40.0)  # 0->1 has no successor on 2->x
    assert all(math.isinf(needs[i].changes) for i in range(3))


def test_a_lane_that_goes_straight_is_preferred_to_an_equal_detour():
    # Two parallel lanes that both lead on: each goes straight, no lane change needed.
    lanes = merge_road(ending=False, after_m=100.0)
    needs = lane_needs(lanes, ("a->b", "b->c"), change_m=40.0)
    assert needs[0].leads_on and needs[1].leads_on and needs[0].leave_m == math.inf


def _events(tracker: RouteTracker, *worlds) -> list[tuple[EventKind, str]]:
    return [(e.kind, e.detail) for w in worlds for e in tracker.events(w)]


def test_the_exit_lane_is_the_destination_reached():
    lanes = exit_road()
    tracker = RouteTracker(lanes, ROUTE, decision_dt_s=1.0)
    tracker.start(ego_world(lanes, 5, 20.0))
    events = _events(
        tracker, ego_world(lanes, 5, 50.0, target_lane_id=6, time_s=1.0), ego_world(lanes, 6, 80.0)
    )
    assert events == [(EventKind.DESTINATION, "1->2:3")], "once, when it steers into the exit lane"


def test_the_ramp_counts_only_when_reached_from_the_exit_lane_or_the_one_beside_it():
    lanes = exit_road()
    for before in (6, 5):  # in the exit lane, or changing into it and off its end between two decisions
        legit = RouteTracker(lanes, ROUTE, decision_dt_s=1.0)
        legit.start(ego_world(lanes, before, 98.0))
        assert _events(legit, ego_world(lanes, 10, 20.0)) == [(EventKind.DESTINATION, "2->x:0")]
    far = RouteTracker(lanes, ROUTE, decision_dt_s=1.0)
    far.start(ego_world(lanes, 4, 98.0))
    assert _events(far, ego_world(lanes, 10, 20.0)) == []
    # highway-env's route following steers a vehicle at the end of lane 1->2:0 onto the ramp across
    # the lanes beside it: that is not an exit taken.
    swerve = RouteTracker(lanes, ROUTE, decision_dt_s=1.0)
    swerve.start(ego_world(lanes, 3, 98.0))
    assert _events(swerve, ego_world(lanes, 7, 5.0, target_lane_id=10)) == [(EventKind.OFF_ROUTE, "2->3:0")]
    assert _events(swerve, ego_world(lanes, 10, 30.0)) == [], "nothing after the route is missed"


def test_driving_on_towards_the_exit_says_nothing():
    lanes = exit_road()
    tracker = RouteTracker(lanes, ROUTE, decision_dt_s=1.0)
    tracker.start(ego_world(lanes, 0, 100.0))
    assert _events(tracker, *(ego_world(lanes, k, 50.0 + 100 * k) for k in range(3))) == []


@pytest.mark.parametrize("start", [0, 5])
def test_a_clone_of_the_tracker_keeps_its_own_progress(start):
    import copy

    lanes = exit_road()
    tracker = RouteTracker(lanes, ROUTE, decision_dt_s=1.0)
    tracker.start(ego_world(lanes, start, 10.0))
    twin = copy.copy(tracker)
    assert _events(twin, ego_world(lanes, 6, 50.0)) == [(EventKind.DESTINATION, "1->2:3")]
    assert _events(tracker, ego_world(lanes, 6, 50.0)) == [(EventKind.DESTINATION, "1->2:3")]


def test_after_the_destination_the_end_of_the_route_is_arrival():
    lanes = exit_road()
    tracker = RouteTracker(lanes, ROUTE, decision_dt_s=1.0)
    tracker.start(ego_world(lanes, 6, 50.0))
    ramp = [ego_world(lanes, 10, s, speed_mps=25.0) for s in (20.0, 170.0, 180.0, 200.0)]
    assert _events(tracker, *ramp) == [(EventKind.DESTINATION, "2->x:0"), (EventKind.TASK_END, "arrived")]
    # Missing the exit and swerving onto the ramp is no arrival either.
    swerve = RouteTracker(lanes, ROUTE, decision_dt_s=1.0)
    swerve.start(ego_world(lanes, 3, 99.0))
    assert _events(swerve, ego_world(lanes, 7, 5.0), *ramp) == [(EventKind.OFF_ROUTE, "2->3:0")]
