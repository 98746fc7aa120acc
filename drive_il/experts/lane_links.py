"""highway-env's connected-lane leaders, measured as it measures them: on the follower's own lane.

With ``neighbour_vehicles_connected_lanes`` (roundabout-v1, intersection-v2) an IDM vehicle's
leader search (``Road.neighbour_vehicles``) also looks at the lanes leaving its lane's end node,
one per road (the lane of the same index, else lane 0). Its IDM gap is then
``lane_distance_to``: the difference of the two positions' longitudinal coordinates on the
follower's *own* lane. Where the next lane continues its lane that is the distance along the
road, but at an intersection the lanes leaving an exit's end node include the entry lane of the
same arm, which runs back beside the exit: a vehicle leaving the junction then finds a vehicle
coming in on that arm a few metres "ahead" and closing at both their speeds, brakes at its limit,
and reverses into the junction. The planner predicts that too, or it would meet those vehicles
where it expects none.

Lane ends are highway-env's node names, read from :attr:`Lane.segment` (``"start->end"``).
"""

from __future__ import annotations

import numpy as np

from drive_il.experts.paths import Chain, ChainSet, polyline_set
from drive_il.sim.world import Lane, World


def _nodes(lane: Lane) -> tuple[str, str] | None:
    start, sep, end = lane.segment.partition("->")
    return (start, end) if sep else None


def next_lanes(lanes: tuple[Lane, ...], lane_id: int) -> frozenset[int]:
    """The lanes highway-env searches after ``lane_id``: per road leaving its end node, the lane of
    the same index, else that road's lane 0."""
    nodes = _nodes(lanes[lane_id])
    if nodes is None:
        return frozenset()
    index = lanes[lane_id].index_in_segment
    roads: dict[str, dict[int, int]] = {}
    for lane in lanes:
        ends = _nodes(lane)
        if ends is not None and ends[0] == nodes[1]:
            roads.setdefault(lane.segment, {})[lane.index_in_segment] = lane.id
    return frozenset(by_index.get(index, by_index.get(0, -1)) for by_index in roads.values()) - {-1}


def linked_tables(
    world: World, chains: list[Chain], packed: ChainSet, s_m: np.ndarray, step_m: float, samples: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where each vehicle is on each other's own lane while it drives a lane linked after it.

    Returns ``(linked, along_m, lane_end_m)``: ``(N, N, G)`` whether vehicle j at its g-th sample
    (``s_m[j] + g * step_m`` along its chain) is on a lane that vehicle i's current lane links to
    that does not continue it where it ends (not a successor); the longitudinal coordinate of that sample on i's current lane,
    in i's chain arc length [m]; and ``(N,)`` where i's current lane ends on its chain (past it the
    link no longer holds) [m]. Row 0 (the ego, which no rule moves) is never linked.
    """
    n = len(chains)
    linked = np.zeros((n, n, samples), bool)
    along = np.zeros((n, n, samples))
    lane_end = np.full(n, np.inf)
    grid = s_m[None, :] + step_m * np.arange(samples)[:, None]  # (G, N)
    lane_at = packed.lane_ids[np.arange(n), packed.lane_at(grid)]  # (G, N)
    xy, _ = packed.locate(grid)
    for i in range(1, n):
        chain = chains[i]
        if not chain.lane_ids:
            continue
        own = chain.lane_ids[0]
        # a successor continues the lane where it ends: there the chain's own geometry is the gap
        after = next_lanes(world.lanes, own) - set(world.lanes[own].successor_ids)
        on = np.isin(lane_at, list(after))
        on[:, i] = False
        if not on.any():
            continue
        lane_end[i] = chain.lane_start_m[1] if len(chain.lane_ids) > 1 else np.inf
        linked[i] = on.T
        rows, cols = np.nonzero(on)
        s_on, _ = polyline_set(world.lanes[own].centerline_m).project(xy[rows, cols][:, None, :])
        along[i, cols, rows] = s_on[:, 0] + chain.lane_offset_m[0]
    return linked, along, lane_end
