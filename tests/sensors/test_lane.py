"""The lane camera and the lane geometry it reads, on hand-built curved lanes."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from drive_il.config import LaneSensorConfig
from drive_il.sensors.lane import LaneSensor, lane_features
from drive_il.sim.lane_geometry import arc_lengths, point_and_heading
from drive_il.sim.world import Lane

RADIUS_M = 50.0


def circle_lane(
    lane_id: int = 0, *, start_rad: float = 0.0, span_rad: float = math.pi / 2, successors=()
) -> Lane:
    """A counter-clockwise arc of radius 50 m about the origin, sampled every degree."""
    phi = start_rad + np.linspace(0.0, span_rad, int(math.degrees(span_rad)) + 1)
    centre = RADIUS_M * np.stack([np.cos(phi), np.sin(phi)], axis=1)
    return Lane(id=lane_id, key=f"arc{lane_id}", segment=f"arc{lane_id}", index_in_segment=0, centerline_m=centre,
                width_m=4.0, speed_limit_mps=10.0, length_m=float(arc_lengths(centre)[-1]),
                successor_ids=tuple(successors))  # fmt: skip


def test_arc_length_and_heading_on_a_circle():
    lane = circle_lane()
    assert arc_lengths(lane.centerline_m)[-1] == pytest.approx(RADIUS_M * math.pi / 2, rel=1e-4)
    # a quarter of the way along the arc: angle pi/8, heading tangent to the circle
    point, heading = point_and_heading((lane,), lane, RADIUS_M * math.pi / 8)
    assert np.hypot(*point) == pytest.approx(RADIUS_M, rel=1e-4)
    assert math.atan2(point[1], point[0]) == pytest.approx(math.pi / 8, abs=1e-3)
    assert heading == pytest.approx(math.pi / 8 + math.pi / 2, abs=math.radians(1))


def test_geometry_follows_successors_past_a_lane_end():
    first, second = circle_lane(0, successors=(1,)), circle_lane(1, start_rad=math.pi / 2)
    lanes = (first, second)
    _, heading = point_and_heading(lanes, first, first.length_m + RADIUS_M * math.pi / 4)
    expected = math.pi / 2 + math.pi / 4 + math.pi / 2
    assert abs(math.remainder(heading - expected, 2 * math.pi)) < math.radians(1)
    point, _ = point_and_heading(lanes, second, 1e6)  # the road ends: its last point
    assert point == pytest.approx(second.centerline_m[-1])


def test_lane_features_read_offset_heading_error_and_the_bend_ahead(make_world):
    lane = circle_lane()
    s = 10.0
    point, heading = point_and_heading((lane,), lane, s)
    world = make_world(
        [point], headings=[heading + 0.1], speeds=[8.0], lateral_offsets=[0.7], lane_headings=[heading]
    )
    world = dataclasses.replace(
        world,
        lanes=(lane,),
        vehicles=dataclasses.replace(world.vehicles, lane_longitudinal_m=np.array([s])),
    )
    offset, error, speed, bend = lane_features(world, (RADIUS_M * 0.2,))
    assert (offset, speed) == (pytest.approx(0.7), pytest.approx(8.0))
    assert error == pytest.approx(0.1)
    assert bend == pytest.approx(0.2, abs=0.02), "10 m ahead on a 50 m circle the lane has turned 0.2 rad"


def test_the_sensor_adds_seeded_noise_and_latency(make_world):
    world = make_world([[10.0, 0.0]], lateral_offsets=[0.5])
    config = LaneSensorConfig(
        offset_noise_m=0.1, heading_noise_rad=0.0, preview_m=(5.0, 10.0), latency_steps=1
    )
    a, b = LaneSensor(config), LaneSensor(config)
    a.reset(np.random.default_rng(3))
    b.reset(np.random.default_rng(3))
    first = a.observe(world)
    assert first.dtype == np.float32 and first.shape == a.spec.shape == (5,)
    assert np.array_equal(first, b.observe(world))
    assert first[0] != pytest.approx(0.5, abs=1e-6) and abs(first[0] - 0.5) < 0.5
    moved = dataclasses.replace(
        world, vehicles=dataclasses.replace(world.vehicles, lateral_offset_m=np.array([2.0]))
    )
    assert a.observe(moved)[0] == first[0], "one step of latency: the previous frame"
    assert a.spec.names[3:] == ("lane_heading_change_5m", "lane_heading_change_10m")
