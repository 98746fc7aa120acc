"""Each vehicle's path as a lane chain: one polyline with arc length, and the maps to and from it.

The straight planner (:mod:`.frame`) puts every vehicle in one Cartesian frame around the ego,
which on a roundabout turns a vehicle ahead on the ring into one beside the ego. Here every
vehicle instead gets its own chain: the centre lines of the lanes it will drive
(:attr:`World.routes`, else the first successor of each lane), joined end to start, and the
planner moves it in curvilinear coordinates ``(s, d)`` along that chain: ``s`` arc length [m]
from the start of its first lane, ``d`` lateral offset [m] with the sign of
``lateral_offset_m`` (highway-env: positive towards the lane's right, the direction
``(-sin h, cos h)`` in the world frame).

Where a lane's successor does not start at its end (a roundabout entry joins the ring
part-way along, as highway-env switches the vehicle to the closest point of the next lane),
the chain continues at the projection of the lane end onto the next lane.

:class:`ChainSet` packs J chains into padded arrays so that locating or projecting points on
every chain at once is a few numpy operations, whatever J.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drive_il.sim.world import Lane, World

_SHIFT_M = 1e6
"""Arc-length shift between chains in :class:`ChainSet`'s search key (far beyond any chain's length)."""
MAX_LANES = 24
"""Lanes a chain follows at most (an unknown route on a roundabout would otherwise loop)."""


@dataclass(frozen=True, eq=False)
class Chain:
    """One vehicle's lane chain.

    Attributes:
        points_m: ``(M, 2)`` polyline vertices, world frame [m], M >= 2.
        lane_ids: the lanes in driving order.
        lane_start_m: ``(L,)`` chain arc length where each lane begins on the chain [m].
        lane_offset_m: ``(L,)`` chain arc length minus the arc length along the lane's own
            centre line, per lane [m]: a point at ``u`` along lane ``l`` is at ``u + offset`` here.
        priority: ``(L,)`` each lane's :attr:`Lane.priority`.
        speed_limit_mps: ``(L,)`` each lane's limit [m/s] (NaN where none).
    """

    points_m: np.ndarray
    lane_ids: tuple[int, ...]
    lane_start_m: np.ndarray
    lane_offset_m: np.ndarray
    priority: np.ndarray
    speed_limit_mps: np.ndarray

    @property
    def s_m(self) -> np.ndarray:
        """``(M,)`` arc length of every vertex [m]."""
        steps = np.linalg.norm(np.diff(self.points_m, axis=0), axis=1)
        return np.concatenate([[0.0], np.cumsum(steps)])

    def lane_at(self, s_m: np.ndarray) -> np.ndarray:
        """Index into :attr:`lane_ids` of the lane at arc length ``s_m`` (any shape)."""
        return np.maximum(np.searchsorted(self.lane_start_m, s_m, side="right") - 1, 0)


def arc_length(points_m: np.ndarray) -> np.ndarray:
    """``(M,)`` cumulative length of a polyline ``(M, 2)`` [m]."""
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points_m, axis=0), axis=1))])


def project_on_polyline(points_m: np.ndarray, p_m: np.ndarray) -> tuple[float, float]:
    """``(s, d)`` of the point ``p_m`` ``(2,)`` on the polyline ``points_m`` ``(M, 2)``: nearest point.

    ``d`` is signed towards ``(-sin h, cos h)`` of the nearest segment. Points before the first
    vertex or past the last project onto the extended end segments.
    """
    s, d = polyline_set(points_m).project(np.asarray(p_m, float)[None, :])
    return float(s[0]), float(d[0])


def polyline_set(points_m: np.ndarray) -> ChainSet:
    """A :class:`ChainSet` of the one polyline ``points_m`` ``(M, 2)``, to project many points on it."""
    return ChainSet.of([polyline_chain(points_m)])


def polyline_chain(points_m: np.ndarray) -> Chain:
    """A chain of no lanes along the polyline ``points_m`` ``(M, 2)``: geometry only."""
    return Chain(
        points_m=np.asarray(points_m, float),
        lane_ids=(),
        lane_start_m=np.zeros(1),
        lane_offset_m=np.zeros(1),
        priority=np.zeros(1, int),
        speed_limit_mps=np.full(1, np.nan),
    )


def lane_sequence(world: World, row: int, *, look_m: float) -> tuple[int, ...]:
    """The lanes vehicle ``row`` will drive: its route, continued by first successors to ``look_m``.

    Without a known route it starts on the lane it steers to (its own when not changing lanes).
    Empty when the vehicle is on no known lane.
    """
    v = world.vehicles
    route = world.route_of(row)
    if not route:
        start = int(v.target_lane_id[row]) if v.target_lane_id[row] >= 0 else int(v.lane_id[row])
        if start < 0:
            return ()
        route = (start,)
    lanes = list(route[:MAX_LANES])
    ahead = sum(world.lanes[i].length_m for i in lanes) - float(v.lane_longitudinal_m[row])
    while ahead < look_m and len(lanes) < MAX_LANES:
        following = world.lanes[lanes[-1]].successor_ids
        if not following:
            break
        lanes.append(following[0])
        ahead += world.lanes[following[0]].length_m
    return tuple(lanes)


def build_chain(lanes: tuple[Lane, ...], lane_ids: tuple[int, ...], *, end_m: float = math.inf) -> Chain:
    """The chain through ``lane_ids`` (at least one), cut a vertex past arc length ``end_m``.

    Each next lane is entered at the projection of the previous polyline's end onto it, and the
    polyline goes on from there, so arc length runs on continuously along the chain.
    """
    first = lanes[lane_ids[0]]
    points = [first.centerline_m]
    starts, offsets = [0.0], [0.0]
    length = float(arc_length(first.centerline_m)[-1])
    used = [lane_ids[0]]
    for lane_id in lane_ids[1:]:
        if length > end_m:
            break
        centre = lanes[lane_id].centerline_m
        u_join, _ = project_on_polyline(centre, points[-1][-1])
        u = arc_length(centre)
        u_join = float(np.clip(u_join, 0.0, u[-1]))
        after = centre[u > u_join + 1e-6]
        if after.shape[0] == 0:
            continue
        joined = np.vstack([_at(centre, u, u_join)[None, :], after])
        step = float(np.linalg.norm(joined[0] - points[-1][-1]))
        starts.append(length)
        offsets.append(length + step - u_join)
        length += step + float(arc_length(joined)[-1])
        points.append(joined[1:] if step < 1e-9 else joined)
        used.append(lane_id)
    polyline = np.vstack(points)
    s = arc_length(polyline)
    keep = np.flatnonzero(s <= end_m)
    last = min(int(keep[-1]) + 2, polyline.shape[0]) if keep.size else polyline.shape[0]
    chain_lanes = [lanes[i] for i in used]
    return Chain(
        points_m=polyline[: max(last, 2)],
        lane_ids=tuple(used),
        lane_start_m=np.array(starts),
        lane_offset_m=np.array(offsets),
        priority=np.array([lane.priority for lane in chain_lanes], int),
        speed_limit_mps=np.array([lane.speed_limit_mps for lane in chain_lanes], float),
    )


def _at(points_m: np.ndarray, u: np.ndarray, at_m: float) -> np.ndarray:
    """The point at arc length ``at_m`` of a polyline with vertex arc lengths ``u``."""
    return np.array([np.interp(at_m, u, points_m[:, 0]), np.interp(at_m, u, points_m[:, 1])])


def straight_chain(position_m: np.ndarray, heading_rad: float, *, look_m: float) -> Chain:
    """A two-point chain along ``heading_rad`` from a little behind ``position_m``: a vehicle on no lane."""
    direction = np.array([math.cos(heading_rad), math.sin(heading_rad)])
    return polyline_chain(np.stack([position_m - 10.0 * direction, position_m + look_m * direction]))


@dataclass(frozen=True, eq=False)
class ChainSet:
    """J chains in padded arrays, ``(J, S)`` segments each (padding repeats a chain's last segment).

    Attributes:
        start_m: ``(J, S, 2)`` segment start points [m].
        direction: ``(J, S, 2)`` unit segment directions.
        seg_s_m: ``(J, S)`` arc length at each segment's start [m] (padding: ``inf``).
        length_m: ``(J, S)`` segment lengths [m].
        heading_rad: ``(J, S)`` segment headings [rad].
        segments: ``(J,)`` real segments per chain.
        lane_ids: ``(J, L)`` each chain's lanes (padding repeats the last; -1 for a chain of no lane).
        priority: ``(J, L)`` their :attr:`Lane.priority`.
        _keys: ``(J * S,)`` every segment's arc length, chain ``j``'s shifted by ``j * _SHIFT_M``.
        _lane_keys: ``(J * L,)`` the same for where each lane starts.
    """

    start_m: np.ndarray
    direction: np.ndarray
    seg_s_m: np.ndarray
    length_m: np.ndarray
    heading_rad: np.ndarray
    segments: np.ndarray
    lane_ids: np.ndarray
    priority: np.ndarray
    _keys: np.ndarray
    _lane_keys: np.ndarray

    @classmethod
    def of(cls, chains: list[Chain]) -> ChainSet:
        count = np.array([c.points_m.shape[0] - 1 for c in chains])
        width = int(count.max(initial=1))
        j = len(chains)
        start, direction = np.zeros((j, width, 2)), np.zeros((j, width, 2))
        seg_s, length = np.full((j, width), np.inf), np.ones((j, width))
        for i, chain in enumerate(chains):
            p, n = chain.points_m, count[i]
            delta = np.diff(p, axis=0)
            lengths = np.maximum(np.linalg.norm(delta, axis=1), 1e-9)
            start[i, :n], start[i, n:] = p[:-1], p[-2]
            direction[i, :n], direction[i, n:] = delta / lengths[:, None], delta[-1] / lengths[-1]
            seg_s[i, :n] = arc_length(p)[:-1]
            length[i, :n], length[i, n:] = lengths, lengths[-1]
        heading = np.arctan2(direction[..., 1], direction[..., 0])
        padded = np.where(np.isfinite(seg_s), seg_s, 0.5 * _SHIFT_M)
        shift = np.arange(j)[:, None] * _SHIFT_M
        lanes = max((len(c.lane_start_m) for c in chains), default=1)
        lane_ids, priority = np.full((j, lanes), -1), np.zeros((j, lanes), int)
        lane_start = np.full((j, lanes), 0.5 * _SHIFT_M)
        for i, chain in enumerate(chains):
            m = len(chain.lane_start_m)
            lane_start[i, :m] = chain.lane_start_m
            lane_start[i, 0] = -0.5 * _SHIFT_M  # before the first lane is still the first lane
            if chain.lane_ids:
                lane_ids[i, :m], lane_ids[i, m:] = chain.lane_ids, chain.lane_ids[-1]
                priority[i, :m], priority[i, m:] = chain.priority, chain.priority[-1]
        lane_keys = (lane_start + shift).ravel()
        return cls(
            start,
            direction,
            seg_s,
            length,
            heading,
            count,
            lane_ids,
            priority,
            (padded + shift).ravel(),
            lane_keys,
        )

    def lane_at(self, s_m: np.ndarray) -> np.ndarray:
        """Column into :attr:`lane_ids` of the lane each chain is on at ``s_m`` ``(..., J)``."""
        j = np.arange(self.segments.shape[0])
        width = self.lane_ids.shape[1]
        flat = np.searchsorted(self._lane_keys, np.asarray(s_m, float) + j * _SHIFT_M, side="right") - 1
        return np.minimum(np.maximum(flat - j * width, 0), width - 1)

    def locate(self, s_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World positions ``(..., J, 2)`` and headings ``(..., J)`` at arc lengths ``s_m`` ``(..., J)``.

        Beyond either end a chain goes on straight along its end segment.
        """
        s_m = np.asarray(s_m, float)
        j = np.arange(self.segments.shape[0])
        width = self.seg_s_m.shape[1]
        # One sorted key over every chain (chain j's arc lengths shifted by j * _SHIFT_M), so one
        # searchsorted finds the segment of every query on its own chain.
        flat = np.searchsorted(self._keys, s_m + j * _SHIFT_M, side="right") - 1 - j * width
        k = np.minimum(np.maximum(flat, 0), self.segments - 1)
        along = s_m - self.seg_s_m[j, k]
        xy = self.start_m[j, k] + along[..., None] * self.direction[j, k]
        return xy, self.heading_rad[j, k]

    def project(self, p_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(s, d)`` ``(..., J)`` of points ``p_m`` ``(..., J, 2)``, each on its own chain: the nearest point.

        End segments extend without bound (a point past a chain's end gets ``s`` beyond its length).
        """
        rel = p_m[..., None, :] - self.start_m  # (..., J, S, 2)
        t = (rel * self.direction).sum(axis=-1)
        lo = np.zeros_like(self.length_m)
        lo[:, 0] = -np.inf
        hi = self.length_m.copy()
        last = self.segments - 1
        j = np.arange(self.segments.shape[0])
        hi[j, last] = np.inf
        real = np.arange(self.length_m.shape[1]) < self.segments[:, None]
        t_c = np.minimum(np.maximum(t, lo), hi)
        lateral = rel[..., 1] * self.direction[..., 0] - rel[..., 0] * self.direction[..., 1]
        dist2 = np.where(real, (t - t_c) ** 2 + lateral**2, np.inf)
        k = dist2.argmin(axis=-1)
        pick = k[..., None]
        s = self.seg_s_m[j, k] + np.take_along_axis(t_c, pick, axis=-1)[..., 0]
        d = np.take_along_axis(lateral, pick, axis=-1)[..., 0]
        return s, d


def project_each(chains: ChainSet, p_m: np.ndarray, which: np.ndarray) -> np.ndarray:
    """Arc length ``(K,)`` of each point ``p_m`` ``(K, 2)`` on its own chain ``which`` ``(K,)``: the
    nearest point of that chain (ends extended), as :meth:`ChainSet.project` finds it, for K points."""
    start, direction = chains.start_m[which], chains.direction[which]  # (K, S, 2)
    rel = p_m[:, None, :] - start
    t = (rel * direction).sum(axis=-1)
    last = chains.segments[which] - 1
    columns = np.arange(start.shape[1])[None, :]
    lo = np.where(columns == 0, -np.inf, 0.0)
    hi = np.where(columns == last[:, None], np.inf, chains.length_m[which])
    t_c = np.minimum(np.maximum(t, lo), hi)
    lateral = rel[..., 1] * direction[..., 0] - rel[..., 0] * direction[..., 1]
    dist2 = np.where(columns <= last[:, None], (t - t_c) ** 2 + lateral**2, np.inf)
    k = dist2.argmin(axis=1)
    rows = np.arange(k.shape[0])
    return chains.seg_s_m[which, k] + t_c[rows, k]


def normal(heading_rad: np.ndarray) -> np.ndarray:
    """``(..., 2)`` the direction of positive ``d`` (highway-env's lateral) at headings ``heading_rad``."""
    return np.stack([-np.sin(heading_rad), np.cos(heading_rad)], axis=-1)
