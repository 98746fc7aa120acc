"""The fast vehicles' shortcuts against the numpy calls they stand for, bit for bit."""

from __future__ import annotations

import math
import struct

import numpy as np
from highway_env.road.road import Road, RoadNetwork
from highway_env.vehicle.behavior import IDMVehicle

from drive_il.sim.fast.vehicles import FastIDMVehicle, _clip

EDGES = [0.0, -0.0, 1.0, -1.0, 0.5, math.nan, math.inf, -math.inf, 1e-300, 3.0, -3.0, np.pi / 4, 20, 0, -2]
BOUNDS = [(-1, 1), (0, 20), (0.0, 0.0), (-0.0, 0.0), (0.0, -0.0), (-np.pi / 4, np.pi / 4), (1, -1)]
BOUNDS += [(math.nan, 1.0), (-1.0, math.nan), (-math.inf, math.inf)]


def _bits(x) -> bytes:
    return struct.pack("d", float(x))


def test_clip_is_np_clip_bit_for_bit():
    rng = np.random.default_rng(0)
    values = EDGES + list(rng.uniform(-5, 5, 300))
    values += [np.float64(v) for v in values]
    bounds = BOUNDS + [tuple(b) for b in rng.uniform(-3, 3, (20, 2))]
    for x in values:
        for low, high in bounds:
            expected, got = np.clip(x, low, high), _clip(x, low, high)
            assert _bits(got) == _bits(expected) or (math.isnan(got) and math.isnan(expected)), (x, low, high)


def test_the_fast_step_moves_as_stock_does():
    rng = np.random.default_rng(1)
    road = Road(RoadNetwork.straight_road_network(3))
    for _ in range(500):
        position, heading, speed = rng.uniform(-100, 9000, 2), rng.uniform(-4, 4), rng.uniform(-5, 40)
        action = {"steering": rng.uniform(-0.8, 0.8), "acceleration": rng.uniform(-8, 8)}
        dt = float(rng.choice([1 / 15, 0.2, 1.0]))
        crashed = bool(rng.random() < 0.05)
        twins = [cls(road, position, heading=heading, speed=speed) for cls in (IDMVehicle, FastIDMVehicle)]
        for v in twins:
            v.action, v.crashed = dict(action), crashed
            v.step(dt)
        stock, fast = ([*v.position, v.heading, v.speed, v.timer] for v in twins)
        assert np.array(stock).tobytes() == np.array(fast).tobytes()
