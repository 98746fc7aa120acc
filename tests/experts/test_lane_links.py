"""highway-env's connected-lane leaders on a synthetic arm (an exit beside its entry), and wrecks."""

from __future__ import annotations

import numpy as np

from drive_il.experts.lane_links import chain_offsets, link_matrix, linked_gaps, next_lanes
from drive_il.experts.path_prediction import PathTraffic, settle_crashes
from drive_il.experts.paths import ChainSet, build_chain, polyline_chain
from drive_il.sim.world import Lane


def _lane(lane_id: int, segment: str, start, end, successors=()) -> Lane:
    a, b = np.array(start, float), np.array(end, float)
    return Lane(
        id=lane_id,
        key=f"{segment}:0",
        segment=segment,
        index_in_segment=0,
        centerline_m=np.stack([a, b]),
        width_m=4.0,
        speed_limit_mps=10.0,
        length_m=float(np.linalg.norm(b - a)),
        successor_ids=successors,
    )


def arm() -> tuple[Lane, ...]:
    """An exit ``il->o`` leaving the junction northwards at x = -2, the entry ``o->ir`` of the same arm
    coming back south at x = +2 (it starts at the exit's end node), and the junction lane after it."""
    return (
        _lane(0, "il->o", (-2.0, 0.0), (-2.0, 100.0)),
        _lane(1, "o->ir", (2.0, 100.0), (2.0, 0.0), successors=(2,)),
        _lane(2, "ir->x", (2.0, 0.0), (2.0, -20.0)),
    )


def test_the_exit_links_to_the_entry_of_its_arm_which_does_not_continue_it():
    lanes = arm()
    assert next_lanes(lanes, 0) == {1}
    links = link_matrix(lanes)
    assert links[0, 1]
    assert not links[1, 2], "a successor continues its lane: the chain measures that gap"
    assert not links[:, -1].any() and not links[-1].any()


def test_a_vehicle_coming_in_is_measured_on_the_exit_a_few_metres_ahead():
    lanes = arm()
    follower_chain = build_chain(lanes, (0,))
    lane_set = ChainSet.of([polyline_chain(lane.centerline_m) for lane in lanes])
    offsets = chain_offsets([follower_chain], len(lanes))
    # the follower 10 m up the exit; the other vehicle coming in at y = 16, 4 m to the side
    linked, along = linked_gaps(
        link_matrix(lanes),
        lane_set,
        offsets,
        follower_lane=np.array([[0]]),
        vehicle_lane=np.array([[0, 1]]),
        position_m=np.array([[[-2.0, 10.0], [2.0, 16.0]]]),
    )
    assert linked.tolist() == [[[False, True]]]
    assert along[0, 0, 1] - 10.0 == np.float64(6.0)  # highway-env's lane_distance_to: 6 m, not 100 + 84 m


def test_vehicles_predicted_to_meet_stop_where_they_meet():
    t = np.arange(5.0)
    # two 5 m cars driving at each other along x at 5 m/s, 20 m apart: the boxes touch at step 2
    x = np.stack([5.0 * t, 20.0 - 5.0 * t], axis=-1)[None]  # (1, T, 2)
    traffic = PathTraffic(
        s_m=5.0 * t[None, :, None].repeat(2, axis=2),
        v_mps=np.full((1, 5, 2), 5.0),
        position_m=np.stack([x, np.zeros_like(x)], axis=-1),
        heading_rad=np.broadcast_to(np.array([0.0, np.pi]), (1, 5, 2)).copy(),
    )
    settled = settle_crashes(traffic, np.full(2, 5.0), np.full(2, 2.0))
    np.testing.assert_array_equal(settled.position_m[0, 2:, :, 0], [[10.0, 10.0]] * 3)
    np.testing.assert_array_equal(settled.v_mps[0, :, 0], [5.0, 5.0, 5.0, 0.0, 0.0])
