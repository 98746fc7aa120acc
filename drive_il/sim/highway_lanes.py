"""highway-env's road network as drive-il :class:`~drive_il.sim.world.Lane` s, kept across resets."""

from __future__ import annotations

import math

import numpy as np

from drive_il.sim.world import Lane

_CENTERLINE_STEP_M = 2.0
_CONTINUITY_M = 1.0


class KnownLanes:
    """The lanes of the last few road networks seen, by the network's value: most environments
    build the same network at every reset, and sampling curved centre lines is a third of a
    roundabout reset."""

    def __init__(self, size: int = 4) -> None:
        self._size = size
        self._known: dict[tuple, tuple] = {}

    def of(self, graph: dict) -> tuple[tuple[Lane, ...], dict[tuple, int]]:
        """Every lane of ``graph`` as a :class:`Lane`, and the lane ids by highway-env lane index."""
        key = _network_key(graph)
        known = self._known.get(key)
        if known is None:
            known = self._known[key] = _lanes_of(graph)
            while len(self._known) > self._size:
                self._known.pop(next(iter(self._known)))
        return known


def _lanes_of(graph: dict) -> tuple[tuple[Lane, ...], dict[tuple, int]]:
    """Every lane of a highway-env road graph as a :class:`Lane`, and the ids by lane index."""
    keyed = [
        ((start, end, i), lane)
        for start in graph
        for end in graph[start]
        for i, lane in enumerate(graph[start][end])
    ]
    ids = {key: n for n, (key, _) in enumerate(keyed)}
    lanes = []
    for n, ((start, end, i), lane) in enumerate(keyed):
        tail = lane.position(lane.length, 0.0)
        successors = tuple(
            ids[(end, after, j)]
            for after in graph.get(end, {})
            for j, nxt in enumerate(graph[end][after])
            if np.linalg.norm(nxt.position(0.0, 0.0) - tail) < _CONTINUITY_M
        )
        lanes.append(_lane(n, start, end, i, lane, successors))
    return tuple(lanes), ids


def _network_key(graph: dict) -> tuple:
    """A value two road graphs share exactly when their lanes are the same: the graph's keys and
    every lane's class and attributes (arrays by dtype, shape and bytes)."""
    return tuple(
        (start, end, type(lane), _frozen(vars(lane)))
        for start in graph
        for end in graph[start]
        for lane in graph[start][end]
    )


def _frozen(value):
    if isinstance(value, np.ndarray):
        return (value.dtype.str, value.shape, value.tobytes())
    if isinstance(value, dict):
        return tuple((k, _frozen(v)) for k, v in value.items())
    if isinstance(value, (list, tuple)):
        return tuple(_frozen(v) for v in value)
    return value


def _lane(lane_id: int, start: str, end: str, index: int, lane: object, successors: tuple[int, ...]) -> Lane:
    length = float(lane.length)
    if type(lane).__name__ == "StraightLane" or not math.isfinite(length):
        s = np.array([0.0, length if math.isfinite(length) else 1e4])
    else:
        s = np.linspace(0.0, length, max(2, math.ceil(length / _CENTERLINE_STEP_M) + 1))
    centre = np.array([lane.position(float(si), 0.0) for si in s], np.float64)
    limit = getattr(lane, "speed_limit", None)
    return Lane(
        id=lane_id,
        key=f"{start}->{end}:{index}",
        segment=f"{start}->{end}",
        index_in_segment=index,
        centerline_m=centre,
        width_m=float(lane.width_at(0.0)),
        speed_limit_mps=float(limit) if limit is not None else math.nan,
        length_m=length,
        successor_ids=successors,
        priority=int(getattr(lane, "priority", 0)),
    )
