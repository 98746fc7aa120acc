"""Roll the traffic forward around many candidate ego trajectories at once.

Every other vehicle follows the Intelligent Driver Model with its *privileged*
parameters (desired speed, headway, gaps, delta), reacting to whatever is
ahead of it in its lane band, the candidate ego included, so a candidate that
cuts in sees its new follower brake. Vehicles whose parameters the simulator
does not expose keep their speed (constant-velocity fallback). Lateral motion
converges to the lane each vehicle is steering to.

All arrays carry a leading axis of rows ``R``, one per distinct candidate (candidates
that drive alike share a row: :mod:`.candidates`); one numpy pass per time step serves
every row, so the planner's cost grows with rows and horizon, not with Python loops.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Protocol

import numpy as np

from drive_il.config import ExpertConfig, TaskCost
from drive_il.experts.frame import LaneFrame
from drive_il.sim.world import EGO_INDEX, IDMParameters


@dataclass(frozen=True, eq=False)
class EgoTrajectories:
    """Candidate ego motions in the lane frame, ``(R, T+1)`` each (a row per distinct candidate), step ``dt_s``.

    ``lane`` and ``v_target_mps`` are the lane index and speed each row aims for at each step.
    """

    x_m: np.ndarray
    y_m: np.ndarray
    v_mps: np.ndarray
    accel_mps2: np.ndarray
    lane: np.ndarray
    v_target_mps: np.ndarray

    @property
    def shape(self) -> tuple[int, int]:
        return self.x_m.shape  # type: ignore[return-value]


@dataclass(frozen=True, eq=False)
class Traffic:
    """Predicted traffic, ego included as column 0.

    Attributes:
        x_m, v_mps: ``(R, T+1, N)`` longitudinal position [m] and speed [m/s].
        y_m: ``(R, T+1, N)`` lateral position [m].
    """

    x_m: np.ndarray
    y_m: np.ndarray
    v_mps: np.ndarray


def idm_model(
    p: IDMParameters, speed_limit_mps: float, desired_speed_mps: np.ndarray | None = None
) -> Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]:
    """:func:`idm_acceleration` as a function of ``(v, gap_m, v_lead)``, the parameters' share done once.

    A roll-out evaluates the model at every step with the same parameters; what depends on them
    alone (the capped desired speed, ``2 sqrt(a b)``) is computed here, each number as before.
    """
    v0 = p.desired_speed_mps if desired_speed_mps is None else desired_speed_mps
    if np.isfinite(speed_limit_mps):
        v0 = np.minimum(v0, speed_limit_mps)
    a = p.comfort_accel_mps2
    v0_safe = np.maximum(np.abs(v0), 1e-3)
    sqrt_ab = 2.0 * np.sqrt(a * p.comfort_decel_mps2)
    low, high = -p.max_accel_mps2, p.max_accel_mps2

    def acceleration(v: np.ndarray, gap_m: np.ndarray, v_lead: np.ndarray) -> np.ndarray:
        free = a * (1.0 - np.power(np.maximum(v, 0.0) / v0_safe, p.delta))
        desired = p.min_gap_m + v * p.time_headway_s + v * (v - v_lead) / sqrt_ab
        with np.errstate(divide="ignore", invalid="ignore"):
            interaction = np.where(np.isfinite(gap_m), a * (desired / np.maximum(gap_m, 1e-3)) ** 2, 0.0)
        # np.minimum/np.maximum: np.clip's numbers at a fraction of its call overhead.
        accel = np.minimum(np.maximum(free - interaction, low), high)
        return np.where(np.isfinite(accel), accel, 0.0)

    return acceleration


def idm_acceleration(
    v: np.ndarray,
    gap_m: np.ndarray,
    v_lead: np.ndarray,
    p: IDMParameters,
    speed_limit_mps: float,
    desired_speed_mps: np.ndarray | None = None,
) -> np.ndarray:
    """IDM acceleration [m/s^2] for speeds ``v`` (any shape broadcasting with ``(N,)`` parameters).

    ``gap_m`` is the centre-to-centre distance to the leader (``inf`` when there is none);
    NaN parameters give 0 (constant velocity). ``desired_speed_mps`` overrides the parameters'
    own (MOBIL applies one driver's model to another driver's speed).
    """
    return idm_model(p, speed_limit_mps, desired_speed_mps)(v, gap_m, v_lead)


class EgoController(Protocol):
    """How the candidate egos choose their targets and acceleration during a roll-out.

    The roll-out has one row per distinct candidate, not one per sequence: the controller starts
    it with one and may fork the rows at any step (see :mod:`drive_il.experts.candidates`).
    """

    lane: np.ndarray
    """``(R,)`` int, lane index each row steers to now."""
    v_target: np.ndarray
    """``(R,)`` speed each row tracks now [m/s]."""

    def fork(self, k: int, v: np.ndarray) -> np.ndarray | None:
        """At step ``k``, given each row's speed: the parent row of every new row, or None to keep them."""
        ...

    def accelerate(self, k: int, v: np.ndarray, gap_m: np.ndarray, v_lead: np.ndarray) -> np.ndarray:
        """Acceleration ``(R,)`` [m/s^2] at step ``k`` given the ego's speed and bumper gap to its leader."""
        ...


def _neighbours(x: np.ndarray, y: np.ndarray, centre: np.ndarray, band_m: float):
    """For each vehicle j, the nearest vehicles ahead and behind in the lane centred at ``centre[j]``.

    Returns ``(front, front_gap, rear, rear_gap)``: indices ``(N,)`` and centre distances [m],
    ``inf`` gaps where there is no such vehicle (highway-env's ``neighbour_vehicles``).
    """
    n = x.shape[0]
    in_lane = (np.abs(y[None, :] - centre[:, None]) < band_m) & ~np.eye(n, dtype=bool)
    dx = x[None, :] - x[:, None]
    ahead = np.where(in_lane & (dx >= 0), dx, np.inf)
    behind = np.where(in_lane & (dx < 0), -dx, np.inf)
    front, rear = ahead.argmin(axis=1), behind.argmin(axis=1)
    rows = np.arange(n)
    return front, ahead[rows, front], rear, behind[rows, rear]


def mobil_targets(frame: LaneFrame, idm: IDMParameters, *, band_m: float) -> np.ndarray:
    """Lateral centres ``(N,)`` the traffic heads to, adding the lane changes MOBIL would start now.

    Uses each driver's privileged MOBIL parameters (politeness, minimum gain, braking it may
    impose) exactly as highway-env's ``IDMVehicle.mobil`` does, left side first, so that a
    vehicle about to cut in front of the ego is predicted before it moves.
    """
    target = frame.target_centre_m.copy()
    n, lanes = frame.x_m.shape[0], frame.lanes
    if lanes < 2 or n < 2:
        return target
    x, y, v = frame.x_m, frame.y_m, np.maximum(frame.vx_mps, 0.0)
    own_lane = np.clip(frame.lane_index, 0, lanes - 1)
    own_centre = frame.lane_centres_m[own_lane]
    v0 = np.where(np.isfinite(idm.desired_speed_mps), idm.desired_speed_mps, v)
    deciding = (
        (np.arange(n) != EGO_INDEX)
        & (frame.lane_index >= 0)
        & np.isfinite(idm.delta)
        & (np.abs(target - own_centre) < 0.1)
        & (v >= 1.0)
    )
    if not deciding.any():
        return target
    limit = frame.speed_limit_mps

    def accel(follower: np.ndarray, gap: np.ndarray, leader_v: np.ndarray, exists: np.ndarray) -> np.ndarray:
        a = idm_acceleration(v[follower], gap, leader_v, idm, limit, desired_speed_mps=v0[follower])
        return np.where(exists, a, 0.0)

    old_front, old_front_gap, old_rear, old_rear_gap = _neighbours(x, y, own_centre, band_m)
    has_old_rear = np.isfinite(old_rear_gap)
    self_a = accel(np.arange(n), old_front_gap, v[old_front], np.ones(n, bool))
    old_following_a = accel(old_rear, old_rear_gap, v, has_old_rear)
    old_following_pred_a = accel(old_rear, old_rear_gap + old_front_gap, v[old_front], has_old_rear)
    for side in (-1, 1):  # highway-env's side_lanes order: the right lane wins when both qualify
        new_lane = frame.lane_index + side
        valid = deciding & (new_lane >= 0) & (new_lane < lanes)
        new_centre = frame.lane_centres_m[np.clip(new_lane, 0, lanes - 1)]
        front, front_gap, rear, rear_gap = _neighbours(x, y, new_centre, band_m)
        has_rear = np.isfinite(rear_gap)
        new_following_a = accel(rear, rear_gap + front_gap, v[front], has_rear)
        new_following_pred_a = accel(rear, rear_gap, v, has_rear)
        self_pred_a = accel(np.arange(n), front_gap, v[front], np.ones(n, bool))
        unsafe = new_following_pred_a < -idm.lane_change_max_braking_mps2
        gain = (
            self_pred_a
            - self_a
            + idm.politeness
            * (new_following_pred_a - new_following_a + old_following_pred_a - old_following_a)
        )
        change = valid & ~unsafe & (gain >= idm.lane_change_min_gain_mps2)
        target = np.where(change, new_centre, target)
    return target


def within_reach(
    frame: LaneFrame,
    idm: IDMParameters,
    targets_m: np.ndarray,
    *,
    top_speed_mps: float,
    config: ExpertConfig,
    cost: TaskCost | None = None,
) -> tuple[LaneFrame, IDMParameters, np.ndarray]:
    """Drop the vehicles too far from the ego to matter within the horizon; the ego stays row 0.

    The roll-out costs ``O(C * N^2)`` per step, so a SUMO road with a hundred vehicles spread over
    kilometres is mostly spent on traffic the ego can never meet. With speeds never negative, a
    vehicle's position relative to the ego changes by at most ``horizon * v_max`` (``v_max`` the
    top of every current and desired speed and the ego's ``top_speed_mps``), and the cost terms
    look no further than a headway beyond contact (``min_gap + 2 v_max safe_time_headway``, the
    rear term's worst case) plus the collision margin's growth with that travel. Vehicles whose
    bumper gap to the ego exceeds that cannot touch any cost term; only their effect as leaders
    of the farthest kept vehicles is lost, which moves those away from the ego.
    Call after :func:`mobil_targets`, which should see every neighbour.
    """
    speeds = np.concatenate([frame.vx_mps, idm.desired_speed_mps, [top_speed_mps]])
    v_max = float(np.max(speeds[np.isfinite(speeds)], initial=0.0))
    travel = config.budget.horizon_s * v_max
    cost = cost or TaskCost()  # the headway the cost terms ask for (the scenario's ``cost:``)
    look = max(cost.min_gap_m + 2.0 * v_max * cost.time_headway_s, config.collision_margin_m[0])
    reach = travel * (1.0 + config.margin_growth[0]) + look
    gap = np.abs(frame.x_m) - 0.5 * (frame.length_m + frame.length_m[EGO_INDEX])
    keep = gap <= reach
    keep[EGO_INDEX] = True
    if keep.all():
        return frame, idm, targets_m
    rows = np.flatnonzero(keep)
    return frame.take(rows), idm.take(rows), targets_m[rows]


def with_lane_change_hypotheses(
    frame: LaneFrame, idm: IDMParameters, targets_m: np.ndarray
) -> tuple[LaneFrame, IDMParameters, np.ndarray]:
    """Add a second copy of every vehicle MOBIL expects to change lane, heading to its new lane.

    The original keeps its lane: the planner must be safe whether or not the change happens,
    so neither hypothesis can lure it into a gap that is not there. Returns the extended
    frame, parameters and ``owner`` ``(N + G,)``: the real vehicle each row stands for.
    """
    n = frame.x_m.shape[0]
    movers = np.flatnonzero(np.abs(targets_m - frame.target_centre_m) > 0.1)
    owner = np.concatenate([np.arange(n), movers])
    if movers.size == 0:
        return frame, idm, owner
    extended = {
        name: getattr(frame, name)[owner]
        for name in ("x_m", "y_m", "vx_mps", "vy_mps", "length_m", "width_m", "lane_index", "merge_centre_m")
    }
    extended["target_centre_m"] = np.concatenate([frame.target_centre_m, targets_m[movers]])
    return replace(frame, **extended), idm.take(owner), owner


def simulate(
    frame: LaneFrame,
    idm: IDMParameters,
    controller: EgoController,
    *,
    target_centre_m: np.ndarray,
    band_m: float,
    steps: int,
    dt_s: float,
    lateral_tau_s: float,
) -> tuple[EgoTrajectories, Traffic]:
    """Roll ego candidates and traffic forward together for ``steps`` steps of ``dt_s``.

    The ego reacts to its predicted leader through ``controller``; every other vehicle follows
    IDM behind whatever leads it in its lane band, the candidate ego included. The rows start as
    one; where the controller forks them, every array is re-indexed by the parents, history and
    all, so each row ends up with the whole trajectory of its candidates.
    """
    n, t_len = frame.x_m.shape[0], steps + 1
    decay = np.exp(-np.arange(t_len) * dt_s / lateral_tau_s)[:, None]
    y_others = target_centre_m + (frame.y_m - target_centre_m) * decay  # (T+1, N)
    # Only the ego moves sideways differently from row to row: which pairs of other vehicles share
    # a lane band is known for every step before the loop.
    shared_band = (np.abs(y_others[:, None, :] - y_others[:, :, None]) < band_m) & ~np.eye(n, dtype=bool)
    x, y, v = np.empty((1, t_len, n)), y_others[None].copy(), np.empty((1, t_len, n))
    x[:, 0, :] = frame.x_m
    v[:, 0, :] = np.maximum(frame.vx_mps, 0.0)
    lane = np.empty((1, t_len), dtype=int)
    v_target = np.empty((1, t_len))
    accel_ego = np.zeros((1, t_len))
    alpha = 1.0 - math.exp(-dt_s / lateral_tau_s)
    half_lengths = 0.5 * (frame.length_m[EGO_INDEX] + frame.length_m)
    traffic_accel = idm_model(idm, frame.speed_limit_mps)
    for k in range(t_len):
        parents = controller.fork(k, v[:, k, EGO_INDEX])
        if parents is not None:
            x, y, v, lane, v_target, accel_ego = (a[parents] for a in (x, y, v, lane, v_target, accel_ego))
        xk, vk, yk = x[:, k, :], v[:, k, :], y[:, k, :]
        leader, gap = _leaders(xk, yk, shared_band[k], band_m)
        v_lead = vk[np.arange(vk.shape[0])[:, None], leader]
        ego_gap = gap[:, EGO_INDEX] - half_lengths[leader[:, EGO_INDEX]]
        accel_ego[:, k] = controller.accelerate(k, vk[:, EGO_INDEX], ego_gap, v_lead[:, EGO_INDEX])
        lane[:, k] = controller.lane
        v_target[:, k] = controller.v_target
        if k == t_len - 1:
            break
        accel = traffic_accel(vk, gap, v_lead)
        accel[:, EGO_INDEX] = accel_ego[:, k]
        x[:, k + 1] = xk + vk * dt_s
        v[:, k + 1] = np.maximum(vk + accel * dt_s, 0.0)
        y[:, k + 1, EGO_INDEX] = yk[:, EGO_INDEX] + alpha * (
            frame.lane_centres_m[controller.lane] - yk[:, EGO_INDEX]
        )
    ego = EgoTrajectories(
        x_m=x[:, :, EGO_INDEX].copy(),
        y_m=y[:, :, EGO_INDEX].copy(),
        v_mps=v[:, :, EGO_INDEX].copy(),
        accel_mps2=accel_ego,
        lane=lane,
        v_target_mps=v_target,
    )
    return ego, Traffic(x_m=x, y_m=y, v_mps=v)


def _leaders(
    x: np.ndarray, y: np.ndarray, shared_band: np.ndarray, band_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """Each vehicle's leader in every row: the nearest vehicle ahead within its lane band.

    ``x``, ``y`` are ``(R, N)``, ``shared_band`` ``(N, N)`` says which other vehicles share a band
    (the ego's entries are filled in per row). Returns the leader's index and its centre distance,
    ``(R, N)`` each; ``inf`` (and index 0) where nothing is ahead.
    """
    rows, n = x.shape
    same_band = np.empty((rows, n, n), dtype=bool)
    same_band[:] = shared_band
    ego = np.abs(y - y[:, EGO_INDEX, None]) < band_m  # |y_j - y_ego| is |y_ego - y_j|, to the bit
    same_band[:, EGO_INDEX, :] = ego
    same_band[:, :, EGO_INDEX] = ego
    same_band[:, EGO_INDEX, EGO_INDEX] = False
    dx = x[:, None, :] - x[:, :, None]  # (R, i, j): j ahead of i when > 0
    ahead = np.where(same_band & (dx > 0), dx, np.inf).reshape(rows * n, n)
    leader = ahead.argmin(axis=1)
    # The minimum itself, picked by index: several times cheaper than a second reduction.
    return leader.reshape(rows, n), ahead[np.arange(rows * n), leader].reshape(rows, n)
