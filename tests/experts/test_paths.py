"""Lane chains: arc length and projection on a circle, and a vehicle ahead on a curve found ahead."""

from __future__ import annotations

import numpy as np
import pytest

from drive_il.experts.frame import lane_frame
from drive_il.experts.path_scene import TABLE_STEP_M, path_scene
from drive_il.experts.paths import ChainSet, build_chain, lane_sequence, project_each

from .curved import RADIUS_M, OnLane, crossing, ring, world_on

CHORD_TOLERANCE_M = 0.05
"""A 2 m chord on a 30 m circle is 0.4 mm shorter than its arc and 17 mm from it at most."""
OFF_CENTRE_TOLERANCE_M = 0.1
"""A point ``o`` off the centre line projects onto a chord up to ``o / R`` of half a chord away (0.07 m)."""


def test_arc_length_and_projection_on_a_circle_are_exact():
    lanes = ring()
    chains = ChainSet.of([build_chain(lanes, (0, 1))])
    angles = np.array([0.3, 1.0, 2.5, 3.5, 4.5])
    for offset in (-1.5, 0.0, 2.0):
        # positive d is highway-env's lateral (-sin h, cos h): on this counter-clockwise circle, inwards
        r = RADIUS_M + offset
        points = r * np.stack([np.cos(angles), np.sin(angles)], axis=1)
        s, d = chains.project(points[:, None, :])
        np.testing.assert_allclose(s[:, 0], RADIUS_M * angles, atol=OFF_CENTRE_TOLERANCE_M)
        np.testing.assert_allclose(d[:, 0], -offset, atol=CHORD_TOLERANCE_M)
    xy, heading = chains.locate((RADIUS_M * angles)[:, None])
    expected = RADIUS_M * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    np.testing.assert_allclose(xy[:, 0], expected, atol=CHORD_TOLERANCE_M)
    tangent = np.angle(np.exp(1j * (angles + np.pi / 2 - heading[:, 0])))
    assert np.abs(tangent).max() < 2.0 / RADIUS_M  # within a segment's turn of the tangent


def test_the_chain_follows_successors_and_keeps_arc_length_across_the_join():
    lanes = ring()
    world = world_on(lanes, [OnLane(0, 80.0, 10.0)])
    assert lane_sequence(world, 0, look_m=50.0) == (0, 1)
    chain = build_chain(lanes, (0, 1))
    assert chain.lane_start_m[1] == pytest.approx(np.pi * RADIUS_M, abs=CHORD_TOLERANCE_M)
    assert chain.lane_offset_m[1] == pytest.approx(chain.lane_start_m[1], abs=1e-9)


def test_an_entry_lane_joins_the_next_lane_at_the_projection_of_its_end():
    from .curved import arc_lane, straight_lane

    ring_lane = arc_lane(1, radius_m=RADIUS_M, start_rad=0.0, end_rad=np.pi)
    # an entry ending 1.5 m outside the ring at 30 degrees, tangent to it
    end = (RADIUS_M + 1.5) * np.array([np.cos(np.pi / 6), np.sin(np.pi / 6)])
    tangent = np.array([-np.sin(np.pi / 6), np.cos(np.pi / 6)])
    entry = straight_lane(0, tuple(end - 20 * tangent), tuple(end), priority=0)
    chain = build_chain((entry, ring_lane), (0, 1))
    joined = chain.lane_start_m[1] + 1.5  # the jump onto the ring is the 1.5 m between them
    s_on_ring = chain.lane_offset_m[1] + RADIUS_M * np.pi / 6  # the ring's arc at the join, on the chain
    assert s_on_ring == pytest.approx(joined, abs=CHORD_TOLERANCE_M)


def test_a_vehicle_ahead_on_a_curve_is_ahead_not_beside():
    lanes = ring()
    ego, other = OnLane(0, 10.0, 8.0), OnLane(0, 10.0 + 0.5 * np.pi * RADIUS_M, 8.0)  # a quarter turn on
    world = world_on(lanes, [ego, other])
    scene = path_scene(world, look_m=120.0)
    s, d = scene.ego.project(world.vehicles.position_m[1][None, None, :])
    assert s[0, 0] - scene.ego_s_m == pytest.approx(0.5 * np.pi * RADIUS_M, abs=CHORD_TOLERANCE_M)
    assert abs(d[0, 0]) < CHORD_TOLERANCE_M
    # the straight frame puts it 30 m to the side, 30 m ahead: in no lane of the ego's
    frame = lane_frame(world, horizon_m=120.0)
    assert abs(frame.y_m[1]) > 25.0


def test_a_vehicle_on_a_later_lane_is_seen_ahead_on_the_chain_and_a_crossing_one_only_in_the_crossing():
    lanes = ring()
    world = world_on(lanes, [OnLane(0, 0.0, 8.0), OnLane(0, 20.0, 8.0), OnLane(1, 30.0, 8.0)])
    scene = path_scene(world, look_m=150.0)
    # vehicle 2 now, on vehicle 1's chain: a half circle and 30 m further on
    assert scene.seen_s_m[1, 2, 0] == pytest.approx(np.pi * RADIUS_M + 30.0, abs=CHORD_TOLERANCE_M)
    assert abs(scene.seen_d_m[1, 2, 0]) < CHORD_TOLERANCE_M
    # 10 m later along its own chain, 10 m later on the other's
    assert scene.seen_s_m[1, 2, 5] - scene.seen_s_m[1, 2, 0] == pytest.approx(10.0, abs=CHORD_TOLERANCE_M)

    cross = crossing()
    world = world_on(cross, [OnLane(0, 0.0, 8.0), OnLane(0, 80.0, 8.0), OnLane(1, 90.0, 8.0)])
    scene = path_scene(world, look_m=40.0)
    d = scene.seen_d_m[1, 2]  # the south-north vehicle, 10 m short of the crossing, on the west-east chain
    s_along = 90.0 + TABLE_STEP_M * np.arange(d.shape[0])
    in_band = np.abs(d) < 3.0
    assert in_band.any()
    np.testing.assert_allclose(s_along[in_band], 100.0, atol=3.0)  # only while it is in the crossing


def test_projecting_each_point_on_its_own_chain_is_projecting_on_all():
    lanes = ring()
    chains = ChainSet.of([build_chain(lanes, (0, 1)), build_chain(lanes, (1,)), build_chain(lanes, (0,))])
    rng = np.random.default_rng(2)
    points = rng.uniform(-40, 40, (50, 2))
    which = rng.integers(0, 3, 50)
    s_all, _ = chains.project(np.broadcast_to(points[:, None, :], (50, 3, 2)))
    np.testing.assert_allclose(project_each(chains, points, which), s_all[np.arange(50), which], atol=1e-9)
