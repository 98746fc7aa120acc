"""The planner's view of a :class:`~drive_il.sim.world.World`: a straight lane frame around the ego.

The planner predicts and scores in a Cartesian frame whose origin is the ego
and whose x axis is the heading of the ego's lane: x forward along the road,
y lateral with the sign of ``lateral_offset_m`` (highway-env: to the right).
Side-by-side lanes of the ego's road segment become lateral bands
``y = centre_k``. This is exact on straight roads (highway, merge) and a local
approximation on curved ones (roundabout), and it needs nothing but the World,
so the same planner runs on any backend.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from drive_il.sim.geometry import rotate_to_frame
from drive_il.sim.route_lanes import lane_needs, route_segments
from drive_il.sim.world import EGO_INDEX, Lane, World

_MAX_CHAIN = 50
"""Successor lanes followed when measuring how far a lane goes on."""
PER_VEHICLE = (
    "x_m",
    "y_m",
    "vx_mps",
    "vy_mps",
    "length_m",
    "width_m",
    "target_centre_m",
    "lane_index",
    "merge_centre_m",
)
"""The :class:`LaneFrame` fields with one row per vehicle."""


@dataclass(frozen=True, eq=False)
class LaneFrame:
    """Everything in the ego's lane frame, one row per vehicle (row 0 the ego).

    Attributes:
        x_m, y_m: ``(N,)`` positions [m].
        vx_mps, vy_mps: ``(N,)`` velocities along / across the road [m/s].
        length_m, width_m: ``(N,)`` vehicle sizes [m].
        lane_centres_m: ``(K,)`` lateral centre of each lane of the ego's segment, by index [m].
        lane_ends_m: ``(K,)`` distance ahead at which each of those lanes stops going on [m]
            (``inf`` when it continues beyond the look-ahead); for a lane that goes on but not where
            the ego's route goes (past an exit it must take), where it must start leaving it
            (:func:`route_lane_ends`).
        lane_width_m: width of the ego's lane [m].
        ego_lane: index of the ego's lane in the segment.
        ego_target_lane: index of the lane the ego is steering to (its own lane if unknown).
        target_centre_m: ``(N,)`` lateral centre each other vehicle is heading to [m].
        lane_index: ``(N,)`` each vehicle's lane index in the ego's segment, -1 when it is on another
            segment (a ramp, say).
        merge_centre_m: ``(N,)`` lateral centre a vehicle must merge into because its lane ends within
            the look-ahead with no continuation (the lane beside it, towards lower indices); NaN otherwise.
        speed_limit_mps: the ego lane's limit [m/s] (NaN if none).
        route_onward_m: ``inf`` when the ego's route goes on but no lane of its segment leads there
            without a change (a ramp's lane joining a road: the lane it needs lies beyond its
            segment), so that every lane end counts as one; ``-inf`` otherwise (:func:`route_lane_ends`).
    """

    x_m: np.ndarray
    y_m: np.ndarray
    vx_mps: np.ndarray
    vy_mps: np.ndarray
    length_m: np.ndarray
    width_m: np.ndarray
    lane_centres_m: np.ndarray
    lane_ends_m: np.ndarray
    lane_width_m: float
    ego_lane: int
    ego_target_lane: int
    target_centre_m: np.ndarray
    lane_index: np.ndarray
    merge_centre_m: np.ndarray
    speed_limit_mps: float
    heading_rad: float
    origin_m: np.ndarray
    route_onward_m: float = -math.inf

    @property
    def lanes(self) -> int:
        return int(self.lane_centres_m.shape[0])

    def take(self, rows: np.ndarray) -> LaneFrame:
        """The frame restricted to the vehicles at ``rows`` (an index array starting with the ego)."""
        return replace(self, **{name: getattr(self, name)[rows] for name in PER_VEHICLE})

    def to_world(self, x_m: np.ndarray, y_m: np.ndarray) -> np.ndarray:
        """Frame coordinates back to world positions, ``(..., 2)`` [m]."""
        c, s = math.cos(self.heading_rad), math.sin(self.heading_rad)
        return np.stack([self.origin_m[0] + c * x_m - s * y_m, self.origin_m[1] + s * x_m + c * y_m], axis=-1)


def _distance_on(lanes: tuple[Lane, ...], lane: Lane, travelled_m: float, horizon_m: float) -> float:
    """How far ahead of ``travelled_m`` along ``lane`` the road goes on (``inf`` past ``horizon_m``)."""
    remaining = lane.length_m - travelled_m
    current = lane
    for _ in range(_MAX_CHAIN):
        if remaining > horizon_m:
            return math.inf
        if not current.successor_ids:
            return remaining
        current = lanes[current.successor_ids[0]]
        remaining += current.length_m
    return math.inf


def lane_frame(world: World, *, horizon_m: float, route_change_m: float | None = None) -> LaneFrame:
    """Project ``world`` into the ego's lane frame; ``horizon_m`` bounds the lane-end search.

    With ``route_change_m`` the lane ends also say where the ego's route needs another lane
    (:func:`route_lane_ends`, that much road allowed per lane change); None ignores the route.
    """
    v = world.vehicles
    ego_lane = world.lanes[v.lane_id[EGO_INDEX]]
    heading = float(v.lane_heading_rad[EGO_INDEX])
    rel = rotate_to_frame(v.position_m - v.position_m[EGO_INDEX], heading)
    rel_heading = v.heading_rad - heading
    vx = v.speed_mps * np.cos(rel_heading)
    vy = v.speed_mps * np.sin(rel_heading)

    siblings = sorted((lane for lane in world.lanes if lane.segment == ego_lane.segment), key=_index)
    k0 = ego_lane.index_in_segment
    width = ego_lane.width_m
    ego_centre = -float(v.lateral_offset_m[EGO_INDEX])
    centres = np.array([ego_centre + (lane.index_in_segment - k0) * width for lane in siblings])
    s_ego = float(v.lane_longitudinal_m[EGO_INDEX])
    ends = np.array([_distance_on(world.lanes, lane, s_ego, horizon_m) for lane in siblings])
    onward = -math.inf
    if route_change_m is not None:
        ends, onward = route_lane_ends(
            world, siblings, ends, s_ego, horizon_m=horizon_m, change_m=route_change_m
        )

    target = int(v.target_lane_id[EGO_INDEX])
    ego_target = world.lanes[target].index_in_segment if target >= 0 else k0
    ego_target = int(np.clip(ego_target, 0, len(siblings) - 1))

    # Others: the centre of the lane they steer to (their own lane when not changing).
    own_centre = rel[:, 1] - v.lateral_offset_m
    target_centre = own_centre.copy()
    for i in np.flatnonzero((v.target_lane_id >= 0) & (v.target_lane_id != v.lane_id)):
        own, goal = world.lanes[v.lane_id[i]], world.lanes[v.target_lane_id[i]]
        if own.segment == goal.segment:
            target_centre[i] = own_centre[i] + (goal.index_in_segment - own.index_in_segment) * own.width_m

    lane_index = np.array(
        [
            world.lanes[i].index_in_segment if world.lanes[i].segment == ego_lane.segment else -1
            for i in v.lane_id
        ]
    )
    return LaneFrame(
        x_m=rel[:, 0],
        y_m=rel[:, 1],
        vx_mps=vx,
        vy_mps=vy,
        length_m=v.length_m,
        width_m=v.width_m,
        lane_centres_m=centres,
        lane_ends_m=ends,
        lane_width_m=width,
        ego_lane=k0,
        ego_target_lane=ego_target,
        target_centre_m=target_centre,
        lane_index=lane_index,
        merge_centre_m=_forced_merges(world, horizon_m),
        speed_limit_mps=ego_lane.speed_limit_mps,
        heading_rad=heading,
        origin_m=v.position_m[EGO_INDEX].copy(),
        route_onward_m=onward,
    )


def route_lane_ends(
    world: World,
    siblings: list[Lane],
    ends_m: np.ndarray,
    s_ego_m: float,
    *,
    horizon_m: float,
    change_m: float,
) -> tuple[np.ndarray, float]:
    """``ends_m`` (the ``(K,)`` physical lane ends ahead [m]) with the ego's route's deadlines folded in,
    and :attr:`LaneFrame.route_onward_m`.

    A sibling lane that physically goes on past the point where it stops following the ego's route
    (:mod:`drive_il.sim.route_lanes`: the lanes of a highway beside its exit lane) ends, for the
    planner, where the ego must start leaving it to make the lane changes the route still needs in
    time, ``change_m`` of road per change (``inf`` beyond ``horizon_m``, as physical ends are).
    A lane that physically ends (a ramp's acceleration lane) keeps its own end, and so does every
    lane when the route is unknown, when every lane leads on, or when none can reach the route: then
    nothing changes, bit for bit. When every lane needs a change the route goes on beyond them all.
    """
    route = world.route_of(EGO_INDEX)
    if not route:
        return ends_m, -math.inf
    segments = route_segments(route, world.lanes)
    own = siblings[0].segment
    segments = segments[segments.index(own) :] if own in segments else (own, *segments)
    needs = lane_needs(world.lanes, segments, change_m=change_m)
    out = ends_m
    for k, lane in enumerate(siblings):
        need = needs[lane.id]
        if 0 < need.changes < math.inf and ends_m[k] > need.reach_m - s_ego_m:
            deadline = need.leave_m - s_ego_m
            out = out.copy() if out is ends_m else out
            out[k] = min(ends_m[k], deadline if deadline <= horizon_m else math.inf)
    changes = [needs[lane.id].changes for lane in siblings]
    onward = math.inf if all(0 < c < math.inf for c in changes) else -math.inf
    return out, onward


def _forced_merges(world: World, horizon_m: float) -> np.ndarray:
    """Where vehicles whose lane runs out (a ramp's acceleration lane) will have to go, in the ego frame.

    Follows each vehicle's lane and its successors; when the chain ends within ``horizon_m`` on a
    lane that has a neighbour towards lower indices, the vehicle must merge into that neighbour.
    """
    v = world.vehicles
    heading = float(v.lane_heading_rad[EGO_INDEX])
    out = np.full(len(v), np.nan)
    for i in range(len(v)):
        if i == EGO_INDEX or v.lane_id[i] < 0:
            continue
        lane = world.lanes[v.lane_id[i]]
        remaining = lane.length_m - float(v.lane_longitudinal_m[i])
        for _ in range(_MAX_CHAIN):
            if not lane.successor_ids or remaining > horizon_m:
                break
            lane = world.lanes[lane.successor_ids[0]]
            remaining += lane.length_m
        if lane.successor_ids or remaining > horizon_m or lane.index_in_segment == 0:
            continue
        centre = rotate_to_frame(lane.centerline_m[:1] - v.position_m[EGO_INDEX], heading)[0, 1]
        out[i] = centre - lane.width_m
    return out


def _index(lane: Lane) -> int:
    return lane.index_in_segment
