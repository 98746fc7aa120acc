"""The fast engine's broad-phase bounds on synthetic lanes: each must only ever rule out what
highway-env's exact test would rule out too."""

from __future__ import annotations

import numpy as np
import pytest
from highway_env.road.lane import CircularLane, SineLane, StraightLane

from drive_il.sim.fast.geometry import (
    LaneGeometry,
    box_distance,
    box_reach,
    distance_with_heading,
    maybe_on,
    on_lane,
)

LANES = {
    "straight": StraightLane([0.0, 0.0], [200.0, 0.0]),
    "slanted": StraightLane([10.0, -5.0], [150.0, 60.0], width=3.5),
    "sine": SineLane([0.0, 6.5], [80.0, 6.5], amplitude=3.25, pulsation=2 * np.pi / 160, phase=np.pi / 2),
    "arc": CircularLane([0.0, 0.0], 20.0, np.deg2rad(30), np.deg2rad(140), clockwise=True),
    "arc-ccw": CircularLane([5.0, 5.0], 24.0, np.deg2rad(200), np.deg2rad(-20), clockwise=False),
}


@pytest.fixture(scope="module")
def points() -> np.ndarray:
    return np.random.default_rng(0).uniform(-60, 220, size=(4000, 2))


@pytest.mark.parametrize("name", sorted(LANES))
def test_the_box_is_a_lower_bound_of_the_lane_distance(name: str, points: np.ndarray):
    lane = LANES[name]
    g = LaneGeometry.of(("a", "b", 0), lane)
    assert g.box is not None and g.stock_distance
    for p in points:
        assert box_distance(g.box, float(p[0]), float(p[1])) <= lane.distance(p) + 1e-9


@pytest.mark.parametrize("name", sorted(LANES))
def test_maybe_on_never_rules_out_a_vehicle_on_the_lane(name: str, points: np.ndarray):
    lane = LANES[name]
    g = LaneGeometry.of(("a", "b", 0), lane)
    kept = set(maybe_on(g.near, [(float(x), float(y)) for x, y in points], 1.0))
    ruled_out = 0
    for k, p in enumerate(points):
        if k not in kept:
            ruled_out += 1
            assert not lane.on_lane(p, margin=1)
    assert ruled_out > len(points) // 2, "the test must rule out most far points, or it saves nothing"


@pytest.mark.parametrize("name", sorted(LANES))
def test_distance_from_known_coordinates_is_highway_envs(name: str, points: np.ndarray):
    lane = LANES[name]
    rng = np.random.default_rng(1)
    for p in points[:500]:
        heading = float(rng.uniform(-4, 4))
        s, r = lane.local_coordinates(p)
        assert distance_with_heading(lane, s, r, heading) == lane.distance_with_heading(p, heading)
        assert distance_with_heading(lane, s, r, None) == lane.distance_with_heading(p, None)


@pytest.mark.parametrize("name", sorted(LANES))
def test_a_point_near_a_lane_is_near_its_box(name: str, points: np.ndarray):
    """What the closest-lane search's neighbourhoods rest on: lane distance d puts a point within
    max-norm d + pad of the lane's box."""
    lane = LANES[name]
    xmin, ymin, xmax, ymax, pad = LaneGeometry.of(("a", "b", 0), lane).box
    for p in points:
        outside = max(xmin - p[0], p[0] - xmax, ymin - p[1], p[1] - ymax, 0.0)
        assert outside <= lane.distance(p) + pad + 1e-9


def test_box_reach_bounds_the_box_distance_around_a_box():
    rng = np.random.default_rng(2)
    for _ in range(300):
        a, b = (tuple(np.sort(rng.uniform(-50, 50, 2))) for _ in range(2))
        box = (a[0], b[0], a[1], b[1], 0.0)
        other = (
            *np.sort(rng.uniform(-50, 50, 2)),
            *np.sort(rng.uniform(-50, 50, 2)),
            float(rng.uniform(0, 3)),
        )
        other = (other[0], other[2], other[1], other[3], other[4])
        grow = float(rng.uniform(0, 5))
        reach = box_reach(box, grow, other)
        for _ in range(20):
            px = float(rng.uniform(box[0] - grow, box[2] + grow))
            py = float(rng.uniform(box[1] - grow, box[3] + grow))
            assert box_distance(other, px, py) >= reach - 1e-9


@pytest.mark.parametrize("name", sorted(LANES))
def test_on_lane_from_known_coordinates_is_highway_envs(name: str, points: np.ndarray):
    lane = LANES[name]
    g = LaneGeometry.of(("a", "b", 0), lane)
    assert g.half_width is not None
    for p in points:
        s, r = lane.local_coordinates(p)
        for margin in (0, 1):
            assert on_lane(g, lane, p, s, r, margin) == lane.on_lane(p, s, r, margin=margin)
