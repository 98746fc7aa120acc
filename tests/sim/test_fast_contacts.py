"""The fast engine's contact pruning: a pair it skips must be one stock's own test finds apart."""

from __future__ import annotations

import copy

import numpy as np
from highway_env.road.road import Road, RoadNetwork
from highway_env.vehicle.behavior import IDMVehicle
from highway_env.vehicle.objects import Obstacle

from drive_il.sim.fast.collisions import handle_collisions
from drive_il.sim.fast.contacts import surely_apart


def _pairs(rng: np.random.Generator, n: int, offset: float):
    road = Road(RoadNetwork.straight_road_network(3))
    for _ in range(n):
        centre = rng.uniform(-50, 50, size=2) + offset
        a = IDMVehicle(road, centre, heading=rng.uniform(-np.pi, np.pi), speed=rng.uniform(0, 35))
        near = centre + rng.uniform(-8, 8, size=2)
        if rng.random() < 0.2:
            b = Obstacle(road, near, heading=rng.uniform(-np.pi, np.pi))
        else:
            b = IDMVehicle(road, near, heading=rng.uniform(-np.pi, np.pi), speed=rng.uniform(0, 35))
        yield a, b


def test_a_pair_surely_apart_is_neither_intersecting_nor_about_to():
    rng = np.random.default_rng(0)
    skipped = tested = 0
    for offset in (0.0, 5000.0):
        for a, b in _pairs(rng, 3000, offset):
            dt = float(rng.choice([1 / 15, 0.2, 1.0]))
            intersecting, will_intersect, _ = a._is_colliding(b, dt)
            tested += 1
            if surely_apart(a, b, dt):
                skipped += 1
                assert not intersecting and not will_intersect
    assert skipped > tested // 3, "the test must find most pairs apart, or it saves nothing"


def test_touching_rectangles_are_not_skipped():
    road = Road(RoadNetwork.straight_road_network(3))
    a = IDMVehicle(road, [100.0, 0.0], heading=0.0, speed=0.0)
    b = IDMVehicle(road, [100.0 + a.LENGTH, 0.0], heading=0.0, speed=0.0)  # nose to tail, gap 0
    assert not surely_apart(a, b, 0.2)
    b.position = np.array([100.0 + a.LENGTH + 1e-3, 0.0])
    assert surely_apart(a, b, 0.2)
    a.speed = 1.0  # closes the millimetre within the step
    assert not surely_apart(a, b, 0.2)


def test_the_collision_twin_is_stocks_bit_for_bit():
    """Every outcome of ``handle_collisions`` - impacts, crashes - on pairs near enough to touch."""
    rng = np.random.default_rng(3)
    touching = 0
    for a, b in _pairs(rng, 1500, 300.0):
        dt = float(rng.choice([1 / 15, 0.2]))
        b.position = a.position + rng.uniform(-3, 3, size=2)  # close: most of these touch
        twins = [copy.deepcopy((a, b)) for _ in range(2)]
        twins[0][0].handle_collisions(twins[0][1], dt)
        handle_collisions(*twins[1], dt, {})
        (sa, sb), (fa, fb) = twins
        touching += bool(sa.crashed)
        for stock, fast in ((sa, fa), (sb, fb)):
            assert (stock.crashed, stock.hit) == (fast.crashed, fast.hit)
            assert (
                np.asarray(stock.impact, np.float64).tobytes()
                == np.asarray(fast.impact, np.float64).tobytes()
            )
    assert touching > 300
