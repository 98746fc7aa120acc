"""Where a lane goes: heading and position at an arc length along a lane and its successors.

Pure functions of :class:`~drive_il.sim.world.Lane` centre lines (polylines), so the lane
sensor and the lane-keeping expert read the road the same way on any backend.
"""

from __future__ import annotations

import numpy as np

from drive_il.sim.world import Lane


def arc_lengths(centerline_m: np.ndarray) -> np.ndarray:
    """``(M,)`` cumulative arc length [m] at each point of an ``(M, 2)`` polyline, starting at 0."""
    steps = np.linalg.norm(np.diff(centerline_m, axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(steps)])


def _locate(lanes: tuple[Lane, ...], lane: Lane, s_m: float) -> tuple[Lane, float]:
    """The lane (``lane`` or a successor) that arc length ``s_m`` from ``lane``'s start falls on, and ``s`` on it.

    Past the end of a lane without a successor, the last lane and its length (the road ends there).
    """
    for _ in range(64):
        length = float(arc_lengths(lane.centerline_m)[-1])
        if s_m <= length or not lane.successor_ids:
            return lane, min(s_m, length)
        s_m -= length
        lane = lanes[lane.successor_ids[0]]
    return lane, s_m


def point_and_heading(lanes: tuple[Lane, ...], lane: Lane, s_m: float) -> tuple[np.ndarray, float]:
    """The centre-line point ``(2,)`` [m] and the lane heading [rad] at arc length ``s_m`` along ``lane``.

    Linear between the centre line's samples; the heading is that of the polyline segment.
    """
    lane, s_m = _locate(lanes, lane, s_m)
    points = lane.centerline_m
    s = arc_lengths(points)
    k = int(np.clip(np.searchsorted(s, s_m, side="right") - 1, 0, len(points) - 2))
    d = points[k + 1] - points[k]
    span = float(s[k + 1] - s[k])
    t = (s_m - s[k]) / span if span > 0 else 0.0
    return points[k] + t * d, float(np.arctan2(d[1], d[0]))
