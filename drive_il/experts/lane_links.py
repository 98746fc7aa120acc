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

from drive_il.experts.paths import Chain, ChainSet, project_each
from drive_il.sim.world import Lane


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


def link_matrix(lanes: tuple[Lane, ...]) -> np.ndarray:
    """``(L + 1, L + 1)`` bool: ``[a, b]`` when lane b is a lane highway-env searches after lane a
    (:func:`next_lanes`) that does not continue it where it ends (not a successor); the last row
    and column stand for "no lane" (-1) and are False."""
    out = np.zeros((len(lanes) + 1, len(lanes) + 1), bool)
    for lane in lanes:
        linked = next_lanes(lanes, lane.id) - set(lane.successor_ids)
        out[lane.id, list(linked)] = True
    return out


def chain_offsets(chains: list[Chain], lanes: int) -> np.ndarray:
    """``(J, L + 1)`` each chain's :attr:`Chain.lane_offset_m` by lane id (0 where it does not hold it)."""
    out = np.zeros((len(chains), lanes + 1))
    for i, chain in enumerate(chains):
        for k, lane in enumerate(chain.lane_ids):
            out[i, lane] = chain.lane_offset_m[k]
    return out


def linked_gaps(
    links: np.ndarray,
    lane_set: ChainSet,
    offsets: np.ndarray,
    follower_lane: np.ndarray,
    vehicle_lane: np.ndarray,
    position_m: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Which vehicles each follower finds on a linked lane, and where, measured on its own lane.

    Args:
        links: :func:`link_matrix`.
        lane_set: every lane of the road as one :class:`ChainSet`, by lane id.
        offsets: :func:`chain_offsets` of the followers' chains.
        follower_lane: ``(R, J)`` the lane id each follower is on (-1 for none).
        vehicle_lane: ``(R, N)`` the lane id every vehicle is on, ``position_m`` ``(R, N, 2)`` where.

    Returns:
        ``(R, J, N)`` bool and the vehicle's longitudinal coordinate on the follower's lane, in the
        follower's chain arc length [m] (0 where not linked).
    """
    linked = links[follower_lane[:, :, None], vehicle_lane[:, None, :]]
    along = np.zeros(linked.shape)
    if not linked.any():
        return linked, along
    r, i, j = np.nonzero(linked)
    lane = follower_lane[r, i]
    along[r, i, j] = project_each(lane_set, position_m[r, j], lane) + offsets[i, lane]
    return linked, along
