"""Roll the traffic forward along every vehicle's own lane chain, around many candidate egos at once.

The curvilinear counterpart of :func:`drive_il.experts.prediction.simulate`: each other vehicle
advances its arc length along its chain (:mod:`.path_scene`) with IDM and its privileged
parameters, behind its leader, the nearest vehicle ahead on its own lanes, the candidate ego
included when the ego is on one of them; with ``right_of_way: priority`` it also yields at
crossings as highway-env's ``RegulatedRoad`` makes it (:mod:`.right_of_way`). Its lateral offset
decays to the chain's centre (the lane it steers to). Positions and headings in the world frame
come from the chains at every step, for the oriented-box collision check.

The candidate egos drive the ego's route chain; a lane change is a lateral offset converging to the
neighbour lane's centre with ``lateral_tau_s``. Rows fork at manoeuvre boundaries exactly as in the
straight planner (:class:`~drive_il.experts.candidates.MetaActionController`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drive_il.config import RightOfWay
from drive_il.experts.boxes import contacts
from drive_il.experts.lane_links import linked_gaps
from drive_il.experts.path_scene import TABLE_STEP_M, PathScene
from drive_il.experts.paths import normal
from drive_il.experts.prediction import EgoController, idm_acceleration
from drive_il.experts.right_of_way import (
    CONFLICT_TIMES_S,
    conflicts,
    regulated_speeds,
    regulation_every,
    yielding,
)

MIN_SPEED_MPS = -40.0
"""highway-env's ``Vehicle.MIN_SPEED``: its IDM vehicles brake through zero and reverse when a leader
is too close (IDM's free term stops at v = 0, its interaction term does not), so the prediction
does not stop them at 0 either [m/s]."""


@dataclass(frozen=True, eq=False)
class EgoPaths:
    """Candidate egos, ``(R, T+1)`` each (a row per distinct candidate).

    Attributes:
        s_m, d_m: arc length along and lateral offset from the ego's route chain [m].
        v_mps, accel_mps2: speed [m/s] and acceleration [m/s^2].
        lane, v_target_mps: the lane index in the segment and the speed each row aims for.
        position_m: ``(R, T+1, 2)`` world positions [m]; heading_rad ``(R, T+1)`` [rad].
        lead_gap_m: bumper gap to the vehicle ahead in the ego's band (``inf`` when none) [m].
        rear_gap_m, rear_v_mps: bumper gap to the vehicle behind in the band and its speed.
    """

    s_m: np.ndarray
    d_m: np.ndarray
    v_mps: np.ndarray
    accel_mps2: np.ndarray
    lane: np.ndarray
    v_target_mps: np.ndarray
    position_m: np.ndarray
    heading_rad: np.ndarray
    lead_gap_m: np.ndarray
    rear_gap_m: np.ndarray
    rear_v_mps: np.ndarray


@dataclass(frozen=True, eq=False)
class PathTraffic:
    """The other vehicles, ``(R, T+1, J)``: arc length [m], speed [m/s], world position ``(..., 2)``, heading."""

    s_m: np.ndarray
    v_mps: np.ndarray
    position_m: np.ndarray
    heading_rad: np.ndarray


def simulate_paths(
    scene: PathScene,
    controller: EgoController,
    *,
    steps: int,
    dt_s: float,
    lateral_tau_s: float,
    band_m: float,
    right_of_way: RightOfWay,
) -> tuple[EgoPaths, PathTraffic]:
    """Roll ego candidates and traffic forward together for ``steps`` steps of ``dt_s``."""
    j, t_len = scene.count, steps + 1
    decay = np.exp(-np.arange(t_len) * dt_s / lateral_tau_s)
    d_others = scene.d_m * decay[:, None]  # (T+1, J)
    alpha = 1.0 - math.exp(-dt_s / lateral_tau_s)
    ego = {name: np.zeros((1, t_len)) for name in ("s", "d", "v", "a", "vt", "lead", "rear", "rear_v")}
    ego["lane"] = np.zeros((1, t_len), int)
    ego["xy"], ego["h"] = np.zeros((1, t_len, 2)), np.zeros((1, t_len))
    ego["s"][:, 0], ego["d"][:, 0] = scene.ego_s_m, scene.ego_d_m
    ego["v"][:, 0] = scene.ego_v_mps
    traffic = {"s": np.zeros((1, t_len, j)), "v": np.zeros((1, t_len, j))}
    traffic["xy"], traffic["h"] = np.zeros((1, t_len, j, 2)), np.zeros((1, t_len, j))
    traffic["s"][:, 0], traffic["v"][:, 0] = scene.s_m, scene.v_mps
    desired = np.broadcast_to(scene.idm.desired_speed_mps, (1, j)).copy()
    was_yielding = np.zeros((1, j), bool)
    regulate = right_of_way is RightOfWay.PRIORITY and j > 0
    every = regulation_every(dt_s)
    for k in range(t_len):
        parents = controller.fork(k, ego["v"][:, k])
        if parents is not None:
            for table in (ego, traffic):
                for name in table:
                    table[name] = table[name][parents]
            desired, was_yielding = desired[parents], was_yielding[parents]
        s_e, d_e, v_e = ego["s"][:, k], ego["d"][:, k], ego["v"][:, k]
        xy_e, h_e = _ego_pose(scene, s_e, d_e)
        s_o, v_o = traffic["s"][:, k], traffic["v"][:, k]
        xy_o, h_o = scene.others.locate(s_o)
        xy_o = xy_o + d_others[k][None, :, None] * normal(h_o)
        ego["xy"][:, k], ego["h"][:, k] = xy_e, h_e
        # the box turns back to the chain's heading as the lateral offset decays; a reversing
        # vehicle's does not (highway-env's lane keeping diverges backwards)
        misalign = np.where(v_o < 0.0, scene.heading_error_rad, scene.heading_error_rad * decay[k])
        traffic["xy"][:, k], traffic["h"][:, k] = xy_o, h_o + misalign
        seen_s, seen_d = _seen(scene, np.concatenate([s_e[:, None], s_o], axis=1))
        lead_gap, lead_v, rear_gap, rear_v = _ego_neighbours(scene, seen_s, seen_d, s_e, d_e, v_o, band_m)
        ego["lead"][:, k], ego["rear"][:, k], ego["rear_v"][:, k] = lead_gap, rear_gap, rear_v
        ego["a"][:, k] = controller.accelerate(k, v_e, lead_gap, lead_v)
        ego["lane"][:, k], ego["vt"][:, k] = controller.lane, controller.v_target
        if k == t_len - 1:
            break
        if regulate and k % every == 0:
            now = _yielders(scene, s_e, v_e, s_o, v_o, xy_e, h_e, xy_o, h_o)
            desired = regulated_speeds(desired, was_yielding, now, scene.speed_limit_mps)
            was_yielding = now
        gap, v_lead = _leaders(scene, seen_s, seen_d, s_o, s_e, d_e, v_e, v_o, h_e, h_o, xy_e, xy_o, band_m)
        v0 = np.minimum(desired, scene.speed_limit_mps)
        accel = idm_acceleration(v_o, gap, v_lead, scene.idm, math.nan, desired_speed_mps=v0)
        traffic["s"][:, k + 1] = s_o + v_o * dt_s
        traffic["v"][:, k + 1] = np.maximum(v_o + accel * dt_s, MIN_SPEED_MPS)
        ego["s"][:, k + 1] = s_e + v_e * dt_s
        ego["v"][:, k + 1] = np.maximum(v_e + ego["a"][:, k] * dt_s, 0.0)
        target_d = _target_offset(scene, controller.lane, s_e)
        ego["d"][:, k + 1] = d_e + alpha * (target_d - d_e)
    paths = EgoPaths(
        s_m=ego["s"],
        d_m=ego["d"],
        v_mps=ego["v"],
        accel_mps2=ego["a"],
        lane=ego["lane"],
        v_target_mps=ego["vt"],
        position_m=ego["xy"],
        heading_rad=ego["h"] + _drift_angle(ego["d"], ego["v"], dt_s),
        lead_gap_m=ego["lead"],
        rear_gap_m=ego["rear"],
        rear_v_mps=ego["rear_v"],
    )
    return paths, PathTraffic(traffic["s"], traffic["v"], traffic["xy"], traffic["h"])


def settle_crashes(traffic: PathTraffic, length_m: np.ndarray, width_m: np.ndarray) -> PathTraffic:
    """The traffic with every vehicle predicted to hit another stopped where they meet.

    highway-env does not keep its vehicles apart (entries merge into the ring without yielding),
    and a crashed vehicle brakes to a standstill within about a second (``a = -v``): a wreck on
    the ring that the ego must not drive into. ``length_m``, ``width_m`` are the others' sizes ``(J,)``.
    """
    rows, steps, j = traffic.s_m.shape
    if j < 2:
        return traffic
    a, b = np.triu_indices(j, 1)
    half = 0.5 * np.stack([length_m, width_m], axis=-1)
    hit = contacts(
        traffic.position_m[:, :, a],
        traffic.heading_rad[:, :, a],
        half[a],
        traffic.position_m[:, :, b],
        traffic.heading_rad[:, :, b],
        half[b],
    )  # (R, T+1, P)
    if not hit.any():
        return traffic
    first_pair = np.where(hit.any(axis=1), hit.argmax(axis=1), steps)  # (R, P)
    first = np.full((rows, j), steps)
    for column, vehicle in ((first_pair, a), (first_pair, b)):
        np.minimum.at(first, (np.arange(rows)[:, None], vehicle[None, :]), column)
    until = np.minimum(np.arange(steps)[None, :, None], first[:, None, :])  # (R, T+1, J)

    def held(x: np.ndarray) -> np.ndarray:
        return np.take_along_axis(x, until, axis=1)

    position = np.stack([held(traffic.position_m[..., 0]), held(traffic.position_m[..., 1])], axis=-1)
    moving = np.arange(steps)[None, :, None] <= first[:, None, :]
    return PathTraffic(
        held(traffic.s_m), np.where(moving, traffic.v_mps, 0.0), position, held(traffic.heading_rad)
    )


def _ego_pose(scene: PathScene, s_m: np.ndarray, d_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World positions ``(R, 2)`` and chain headings ``(R,)`` of the candidate egos."""
    xy, heading = scene.ego.locate(s_m[:, None])
    return xy[:, 0] + d_m[:, None] * normal(heading[:, 0]), heading[:, 0]


def _target_offset(scene: PathScene, lane: np.ndarray, s_m: np.ndarray) -> np.ndarray:
    """``(R,)`` the lateral offset [m] from the ego's chain of the lane each candidate steers to, at ``s_m``."""
    shift = np.clip(lane - scene.ego_lane_index, -1, 1) + 1
    g = scene.ego_beside_m.shape[1]
    u = np.clip((s_m - scene.table_origin_m[0]) / TABLE_STEP_M, 0.0, g - 1.0 - 1e-9)
    k = u.astype(int)
    w = u - k
    return (1.0 - w) * scene.ego_beside_m[shift, k] + w * scene.ego_beside_m[shift, k + 1]


def _drift_angle(d_m: np.ndarray, v_mps: np.ndarray, dt_s: float) -> np.ndarray:
    """Heading relative to the chain of an ego moving sideways at ``dd/dt`` [rad], ``(R, T+1)``."""
    if d_m.shape[1] < 2:
        return np.zeros_like(d_m)
    return np.arctan2(np.gradient(d_m, dt_s, axis=1), np.maximum(v_mps, 1.0))


def _seen(scene: PathScene, s_all: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Where every vehicle is on every chain, ``(R, N, N)`` ``[r, chain, vehicle]``: interpolated tables.

    ``s_all`` ``(R, N)`` is every vehicle's arc length on its own chain, the ego first.
    """
    g = scene.seen_s_m.shape[2]
    u = np.clip((s_all - scene.table_origin_m) / TABLE_STEP_M, 0.0, g - 1.0 - 1e-9)
    k = u.astype(int)
    w = (u - k)[:, None, :]
    n = s_all.shape[1]
    chain, vehicle, k = np.arange(n)[None, :, None], np.arange(n)[None, None, :], k[:, None, :]

    def at(table: np.ndarray) -> np.ndarray:
        return (1.0 - w) * table[chain, vehicle, k] + w * table[chain, vehicle, k + 1]

    return at(scene.seen_s_m), at(scene.seen_d_m)


def _ego_neighbours(
    scene: PathScene,
    seen_s: np.ndarray,
    seen_d: np.ndarray,
    s_e: np.ndarray,
    d_e: np.ndarray,
    v_o: np.ndarray,
    band_m: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The ego's leader and follower in its band: bumper gaps and speeds, ``(R,)`` each.

    Every vehicle whose centre is on the ego's chain within the band counts, so a vehicle
    merging in ahead counts as soon as it is within the band (cautious: highway-env's own vehicles
    see it only once it is on their lane). ``inf`` gaps (and speed 0) where there is none.
    """
    rows = np.arange(s_e.shape[0])
    if scene.count == 0:
        inf = np.full(s_e.shape, np.inf)
        return inf, np.zeros_like(s_e), inf, np.zeros_like(s_e)
    in_band = np.abs(seen_d[:, 0, 1:] - d_e[:, None]) < band_m
    dx = seen_s[:, 0, 1:] - s_e[:, None]
    half = 0.5 * (scene.length_m[0] + scene.length_m[1:])
    ahead = np.where(in_band & (dx > 0), dx - half, np.inf)
    behind = np.where(in_band & (dx <= 0), -dx - half, np.inf)
    lead, rear = ahead.argmin(axis=1), behind.argmin(axis=1)
    lead_gap, rear_gap = ahead[rows, lead], behind[rows, rear]
    lead_v = np.where(np.isfinite(lead_gap), v_o[rows, lead], 0.0)
    rear_v = np.where(np.isfinite(rear_gap), v_o[rows, rear], 0.0)
    return lead_gap, lead_v, rear_gap, rear_v


def _leaders(
    scene: PathScene,
    seen_s: np.ndarray,
    seen_d: np.ndarray,
    s_o: np.ndarray,
    s_e: np.ndarray,
    d_e: np.ndarray,
    v_e: np.ndarray,
    v_o: np.ndarray,
    h_e: np.ndarray,
    h_o: np.ndarray,
    xy_e: np.ndarray,
    xy_o: np.ndarray,
    band_m: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Each other vehicle's leader: centre distance along its chain and speed, ``(R, J)`` each.

    Candidates are the others whose centre is within its band along its chain, wherever they drive
    (:attr:`PathScene.seen_s_m`), and the ego, when the lane a candidate ego is on (its chain's lane,
    shifted by its lateral offset) is one of its lanes and the ego is within its band there: an ego
    still on an entry lane is not seen by the traffic on the ring. ``inf`` (speed 0) where nothing leads.
    """
    j = s_o.shape[1]
    dx = seen_s[:, 1:, :] - s_o[:, :, None]  # (R, follower, vehicle): column 0 the ego
    lateral = seen_d[:, 1:, :].copy()
    lateral[:, :, 0] += d_e[:, None]  # the ego's own offset, on chains running beside its own
    shift = np.clip(np.rint(d_e / scene.lane_width_m), -1, 1).astype(int) + 1
    ego_lane = scene.ego_lanes[np.minimum(scene.ego_chain.lane_at(s_e), scene.ego_lanes.shape[0] - 1), shift]
    visible = np.ones(dx.shape, bool)
    visible[:, :, 0] = scene.on_lanes[:, ego_lane].T
    visible[:, :, 1:] &= ~np.eye(j, dtype=bool)
    visible &= np.abs(lateral) < band_m
    own = np.arange(j)
    lane_o = scene.others.lane_ids[own, scene.others.lane_at(s_o)]  # (R, J)
    linked, along = linked_gaps(
        scene.links,
        scene.lane_set,
        scene.chain_offsets,
        lane_o,
        np.concatenate([ego_lane[:, None], lane_o], axis=1),
        np.concatenate([xy_e[:, None, :], xy_o], axis=1),
    )
    dx = np.where(linked, along - s_o[:, :, None], dx)
    every = np.where((visible | linked) & (dx > 0), dx, np.inf)
    lead = every.argmin(axis=2)
    gap = np.take_along_axis(every, lead[..., None], axis=2)[..., 0]
    speeds = np.concatenate([v_e[:, None], v_o], axis=1)
    headings = np.concatenate([h_e[:, None], h_o], axis=1)
    # highway-env's IDM closes on the leader's speed along the follower's heading (``desired_gap``,
    # projected): an oncoming "leader" on a linked lane closes at both speeds
    turn = np.take_along_axis(headings, lead, axis=1) - h_o
    v_lead = np.take_along_axis(speeds, lead, axis=1) * np.cos(turn)
    return gap, np.where(np.isfinite(gap), v_lead, 0.0)


def _yielders(
    scene: PathScene,
    s_e: np.ndarray,
    v_e: np.ndarray,
    s_o: np.ndarray,
    v_o: np.ndarray,
    xy_e: np.ndarray,
    h_e: np.ndarray,
    xy_o: np.ndarray,
    h_o: np.ndarray,
) -> np.ndarray:
    """``(R, J)`` which others yield now: highway-env's regulation on constant-speed predictions."""
    times = CONFLICT_TIMES_S[None, :, None]
    ahead_e, heading_e = scene.ego.locate((s_e[:, None] + v_e[:, None] * times[..., 0])[..., None])
    ahead_o, heading_o = scene.others.locate(s_o[:, None, :] + v_o[:, None, :] * times)
    position = np.concatenate([ahead_e, ahead_o], axis=2)  # (R, K, N, 2)
    heading = np.concatenate([heading_e, heading_o], axis=2)
    conflict = conflicts(position, heading, scene.length_m, scene.width_m)
    own = np.arange(scene.count)
    priority = np.concatenate(
        [
            scene.ego.priority[[0], scene.ego.lane_at(s_e[:, None])],
            scene.others.priority[own, scene.others.lane_at(s_o)],
        ],
        axis=1,
    )
    now_xy = np.concatenate([xy_e[:, None, :], xy_o], axis=1)
    now_h = np.concatenate([h_e[:, None], h_o], axis=1)
    can_yield = np.arange(scene.count + 1) > 0
    return yielding(conflict, priority, now_xy, now_h, can_yield)[:, 1:]
