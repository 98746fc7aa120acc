"""Hand-built curved and crossing roads for the paths-frame tests: lanes, vehicles on them, a World."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drive_il.sim.world import Lane, VehicleStates, World

from .conftest import idm_of

RADIUS_M = 30.0
WIDTH_M = 4.0


def arc_lane(
    lane_id: int, *, radius_m: float, start_rad: float, end_rad: float, index: int = 0, segment: str = "ring"
) -> Lane:
    """A counter-clockwise arc of a circle about the origin, sampled every 2 m (as the backend does)."""
    length = radius_m * (end_rad - start_rad)
    angles = np.linspace(start_rad, end_rad, max(2, int(np.ceil(length / 2.0)) + 1))
    return Lane(
        id=lane_id,
        key=f"{segment}:{index}",
        segment=segment,
        index_in_segment=index,
        centerline_m=radius_m * np.stack([np.cos(angles), np.sin(angles)], axis=1),
        width_m=WIDTH_M,
        speed_limit_mps=np.nan,
        length_m=length,
    )


def straight_lane(
    lane_id: int, start: tuple[float, float], end: tuple[float, float], *, priority: int
) -> Lane:
    a, b = np.array(start, float), np.array(end, float)
    return Lane(
        id=lane_id,
        key=f"s{lane_id}",
        segment=f"s{lane_id}",
        index_in_segment=0,
        centerline_m=np.stack([a, b]),
        width_m=WIDTH_M,
        speed_limit_mps=10.0,
        length_m=float(np.linalg.norm(b - a)),
        priority=priority,
    )


@dataclass(frozen=True)
class OnLane:
    """A vehicle at arc length ``s`` [m] along lane ``lane`` of a road, driving at ``speed`` [m/s].

    ``idm`` False: no IDM parameters (the planner keeps its speed). ``desired`` its IDM desired speed.
    """

    lane: int
    s: float
    speed: float
    idm: bool = True
    desired: float | None = None


def place(lane: Lane, s_m: float) -> tuple[np.ndarray, float]:
    """Position and heading at arc length ``s_m`` along ``lane``'s centre line."""
    p = lane.centerline_m
    u = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    k = int(np.clip(np.searchsorted(u, s_m, side="right") - 1, 0, len(p) - 2))
    t = (s_m - u[k]) / (u[k + 1] - u[k])
    direction = p[k + 1] - p[k]
    return p[k] + t * direction, float(np.arctan2(direction[1], direction[0]))


def world_on(lanes: tuple[Lane, ...], cars: list[OnLane], routes: tuple[tuple[int, ...], ...] = ()) -> World:
    """A World with ``cars`` (the first is the ego) on ``lanes``."""
    n = len(cars)
    poses = [place(lanes[c.lane], c.s) for c in cars]

    idm = idm_of(cars)
    heading = np.array([h for _, h in poses])
    vehicles = VehicleStates(
        id=np.arange(n, dtype=np.int64),
        position_m=np.array([p for p, _ in poses]),
        heading_rad=heading,
        speed_mps=np.array([c.speed for c in cars], float),
        length_m=np.full(n, 5.0),
        width_m=np.full(n, 2.0),
        lane_id=np.array([c.lane for c in cars], np.int32),
        lane_longitudinal_m=np.array([c.s for c in cars], float),
        lateral_offset_m=np.zeros(n),
        lane_heading_rad=heading.copy(),
        target_lane_id=np.array([c.lane for c in cars], np.int32),
        target_speed_mps=np.where(np.arange(n) == 0, cars[0].speed, np.nan),
        crashed=np.zeros(n, bool),
        on_road=np.ones(n, bool),
        idm=idm,
    )
    return World(time_s=0.0, step=0, vehicles=vehicles, lanes=lanes, routes=routes)


def ring(radius_m: float = RADIUS_M) -> tuple[Lane, ...]:
    """A half circle and then a quarter circle: a lane chain that turns through 270 degrees."""
    first = arc_lane(0, radius_m=radius_m, start_rad=0.0, end_rad=np.pi, segment="a")
    second = arc_lane(1, radius_m=radius_m, start_rad=np.pi, end_rad=1.5 * np.pi, segment="b")
    return (
        Lane(**{**_fields(first), "successor_ids": (1,)}),
        second,
    )


def crossing(*, main_priority: int = 3, side_priority: int = 1) -> tuple[Lane, ...]:
    """Two straight lanes crossing at the origin: lane 0 west to east, lane 1 south to north."""
    return (
        straight_lane(0, (-100.0, 0.0), (100.0, 0.0), priority=main_priority),
        straight_lane(1, (0.0, -100.0), (0.0, 100.0), priority=side_priority),
    )


def _fields(lane: Lane) -> dict:
    return {name: getattr(lane, name) for name in lane.__dataclass_fields__}
