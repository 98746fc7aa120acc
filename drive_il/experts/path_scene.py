"""The World as the path planner sees it: every vehicle on its own lane chain (:mod:`.paths`).

Built once per decision. Besides each vehicle's chain and its curvilinear state, it holds, for
every ordered pair of other vehicles, where the one would be on the other's chain as it drives
its own: sampled along its chain and projected onto the other's. highway-env's IDM vehicles take
as leader the nearest vehicle ahead whose centre lies on their lane or a lane connected to it
(``Road.neighbour_vehicles``, ``on_lane`` with a 1 m margin), whatever lane that vehicle itself
is on: a vehicle ahead on the ring, one changing lanes across it, or one crossing a junction.
The tables let the roll-out apply the same test at every step for the price of a lookup.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from drive_il.experts.lane_links import chain_offsets, link_matrix
from drive_il.experts.paths import (
    Chain,
    ChainSet,
    build_chain,
    lane_sequence,
    polyline_chain,
    straight_chain,
)
from drive_il.sim.geometry import wrap_angle
from drive_il.sim.world import EGO_INDEX, IDMParameters, World

TABLE_STEP_M = 2.0
"""Spacing of the samples in :attr:`PathScene.seen_s_m` [m] (the lanes' own centre-line spacing)."""


@dataclass(frozen=True, eq=False)
class PathScene:
    """Chains and curvilinear states; ``J`` other vehicles, columns in world row order after the ego.

    Attributes:
        ego_chain: the ego's route chain.
        ego: its :class:`ChainSet` (one chain).
        ego_s_m, ego_d_m: the ego's arc length and lateral offset on it [m].
        ego_v_mps: its speed [m/s].
        ego_lane_index: index in its segment of the ego chain's first lane.
        lanes: lanes side by side in that segment (the lane changes a candidate can make).
        lane_width_m: width of that lane [m].
        chains: the others' chains, ``J`` of them; ``others`` packs them.
        s_m, d_m, v_mps: ``(J,)`` the others' arc length, lateral offset [m] and speed [m/s]
            (0 for a crashed one, which is braking to a stop; negative for one reversing).
        heading_error_rad: ``(J,)`` each other's heading relative to its chain's there [rad].
        length_m, width_m: ``(J + 1,)`` sizes, ego first [m].
        idm: ``J`` rows of IDM parameters.
        speed_limit_mps: ``(J,)`` limit of each other's current lane (``inf`` where none) [m/s].
        seen_s_m, seen_d_m: ``(N, N, G)`` over every vehicle, the ego first: ``[i, j, g]``, where
            vehicle j, at ``table_origin_m[j] + g * TABLE_STEP_M`` along its chain, is on vehicle i's
            chain: arc length and lateral offset there [m].
        table_origin_m: ``(N,)`` every vehicle's arc length now (the ego's, then ``s_m``) [m].
        links: ``(L + 1, L + 1)`` highway-env's connected-lane links between lanes that do not
            continue one another (:func:`.lane_links.link_matrix`).
        lane_set: every lane of the road as a :class:`ChainSet`, by lane id.
        chain_offsets: ``(J, L + 1)`` each other's chain offset by lane (:func:`.lane_links.chain_offsets`).
        ego_beside_m: ``(3, G)``: the lateral offset from the ego's chain of the chain it drives after a
            lane change to the left, of its own and after one to the right, at the ego chain's samples
            ``table_origin_m[0] + g * TABLE_STEP_M`` [m]: one lane width where the lanes run side by
            side, 0 where the neighbour chain rejoins the route (a single-lane exit).
        ego_lanes: ``(L, 3)`` for each lane of the ego chain, the lane beside it to the left, itself
            and the lane to the right in its segment (-1 where none): where a lateral shift puts the ego.
        on_lanes: ``(J, lanes + 1)`` bool, whether each other's chain holds each lane (the last
            column, lane -1, is never held).
        rows: ``(J,)`` world rows of the others.
    """

    ego_chain: Chain
    ego: ChainSet
    ego_s_m: float
    ego_d_m: float
    ego_v_mps: float
    ego_lane_index: int
    lanes: int
    lane_width_m: float
    chains: tuple[Chain, ...]
    others: ChainSet
    s_m: np.ndarray
    d_m: np.ndarray
    v_mps: np.ndarray
    heading_error_rad: np.ndarray
    length_m: np.ndarray
    width_m: np.ndarray
    idm: IDMParameters
    speed_limit_mps: np.ndarray
    seen_s_m: np.ndarray
    seen_d_m: np.ndarray
    table_origin_m: np.ndarray
    links: np.ndarray
    lane_set: ChainSet
    chain_offsets: np.ndarray
    ego_beside_m: np.ndarray
    ego_lanes: np.ndarray
    on_lanes: np.ndarray
    rows: np.ndarray

    @property
    def count(self) -> int:
        """``J``, the other vehicles."""
        return int(self.s_m.shape[0])


def vehicle_chain(world: World, row: int, *, look_m: float) -> Chain:
    """Vehicle ``row``'s chain to ``look_m`` beyond it (a straight one along its heading off the lanes)."""
    v = world.vehicles
    lane_ids = lane_sequence(world, row, look_m=look_m)
    if not lane_ids:
        return straight_chain(v.position_m[row], float(v.heading_rad[row]), look_m=look_m)
    ahead = float(v.lane_longitudinal_m[row]) + look_m
    return build_chain(world.lanes, lane_ids, end_m=ahead)


def path_scene(world: World, *, look_m: float) -> PathScene:
    """Every vehicle's chain and state, and the pairs' shared stretches."""
    v = world.vehicles
    n = len(v)
    chains = [vehicle_chain(world, row, look_m=look_m) for row in range(n)]
    packed = ChainSet.of(chains)
    s, d = packed.project(v.position_m)
    _, chain_heading = packed.locate(s)
    ego_chain = chains[EGO_INDEX]
    first = world.lanes[ego_chain.lane_ids[0]] if ego_chain.lane_ids else None
    lanes = 1
    if first is not None:
        lanes = sum(1 for lane in world.lanes if lane.segment == first.segment)
    rows = np.arange(1, n)
    others = chains[1:]
    seen_s, seen_d = _seen_by(packed, s, look_m=look_m)
    limits = np.array(
        [
            _limit(world.lanes[int(v.lane_id[r])].speed_limit_mps) if v.lane_id[r] >= 0 else math.inf
            for r in rows
        ]
    )
    return PathScene(
        ego_chain=ego_chain,
        ego=ChainSet.of([ego_chain]),
        ego_s_m=float(s[EGO_INDEX]),
        ego_d_m=float(d[EGO_INDEX]),
        ego_v_mps=max(float(v.speed_mps[EGO_INDEX]), 0.0),
        ego_lane_index=first.index_in_segment if first is not None else 0,
        lanes=lanes,
        lane_width_m=first.width_m if first is not None else 4.0,
        chains=tuple(others),
        others=ChainSet.of(others) if others else packed,
        s_m=s[1:],
        d_m=d[1:],
        v_mps=np.where(v.crashed[1:], 0.0, v.speed_mps[1:]),
        heading_error_rad=wrap_angle(v.heading_rad[1:] - chain_heading[1:]),
        length_m=v.length_m.copy(),
        width_m=v.width_m.copy(),
        idm=_no_model_where(v.idm.take(rows), v.crashed[1:]),
        speed_limit_mps=limits.reshape(-1),
        seen_s_m=seen_s,
        seen_d_m=seen_d,
        table_origin_m=s,
        links=link_matrix(world.lanes),
        lane_set=ChainSet.of([polyline_chain(lane.centerline_m) for lane in world.lanes]),
        chain_offsets=chain_offsets(others, len(world.lanes)),
        ego_beside_m=_neighbour_offsets(world, ego_chain, packed, float(s[EGO_INDEX]), seen_s.shape[2]),
        ego_lanes=_beside(world, ego_chain),
        on_lanes=_held(len(world.lanes), others),
        rows=rows,
    )


def _neighbour_offsets(world: World, chain: Chain, packed: ChainSet, s_m: float, samples: int) -> np.ndarray:
    """``(3, G)`` lateral offsets of the left, own and right neighbour chains (:attr:`PathScene.ego_beside_m`).

    A neighbour chain runs through the lane beside each lane of the route where there is one, and
    through the route's own lane where there is none: after a lane change highway-env keeps the
    vehicle in the new lane and leaves the route's roads by their closest lane.
    """
    out = np.zeros((3, samples))
    if not chain.lane_ids:
        return out
    beside = _beside(world, chain)
    grid = s_m + TABLE_STEP_M * np.arange(samples)
    xy, _ = packed.locate(np.broadcast_to(grid[:, None], (samples, packed.segments.shape[0])))
    own = xy[:, EGO_INDEX]
    for column in (0, 2):
        lanes = tuple(
            int(b) if b >= 0 else lane for b, lane in zip(beside[:, column], chain.lane_ids, strict=True)
        )
        if lanes == chain.lane_ids:
            continue
        neighbour = ChainSet.of([build_chain(world.lanes, lanes, end_m=chain.lane_start_m[-1] + 1e4)])
        _, d = neighbour.project(own[:, None, :])
        out[column] = -d[:, 0]
    return out


def _beside(world: World, chain: Chain) -> np.ndarray:
    """``(L, 3)`` the lanes left of, at and right of each lane of ``chain`` (-1 where none)."""
    by_place = {(lane.segment, lane.index_in_segment): lane.id for lane in world.lanes}
    out = np.full((max(len(chain.lane_ids), 1), 3), -1)
    for k, lane_id in enumerate(chain.lane_ids):
        lane = world.lanes[lane_id]
        for shift in (-1, 0, 1):
            out[k, shift + 1] = by_place.get((lane.segment, lane.index_in_segment + shift), -1)
    return out


def _held(lanes: int, chains: list[Chain]) -> np.ndarray:
    held = np.zeros((len(chains), lanes + 1), bool)
    for i, chain in enumerate(chains):
        held[i, list(chain.lane_ids)] = True
    return held


def _no_model_where(idm: IDMParameters, crashed: np.ndarray) -> IDMParameters:
    """The parameters with NaN (no model: constant speed, here 0) for crashed vehicles, which
    highway-env brakes to a standstill whatever their driver model."""
    return IDMParameters(**{f.name: np.where(crashed, np.nan, getattr(idm, f.name)) for f in fields(idm)})


def _limit(value: float) -> float:
    return value if math.isfinite(value) else math.inf


def _seen_by(chains: ChainSet, s_m: np.ndarray, *, look_m: float) -> tuple[np.ndarray, np.ndarray]:
    """``(N, N, G)`` arc lengths and lateral offsets of every vehicle's samples on every chain.

    Vehicle j's chain is sampled every :data:`TABLE_STEP_M` from ``s_m[j]`` for ``look_m`` (as far
    as it can drive within the horizon); each sample is projected onto each chain i, a vehicle
    index in the second place (leader) and a chain in the first (follower).
    """
    j = s_m.shape[0]
    grid = s_m[None, :] + TABLE_STEP_M * np.arange(int(np.ceil(look_m / TABLE_STEP_M)) + 2)[:, None]
    xy, _ = chains.locate(grid)  # (G, J, 2)
    points = np.broadcast_to(xy[:, :, None, :], (grid.shape[0], j, j, 2))  # (G, leader, follower, 2)
    seen_s, seen_d = chains.project(points)  # (G, leader, follower)
    return seen_s.transpose(2, 1, 0), seen_d.transpose(2, 1, 0)
