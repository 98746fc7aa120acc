"""The planner's cost terms: how bad each candidate's predicted future is, term by term.

Every term is normalised to about [0, 1]. The task terms (collision, headway, speed, comfort,
lane_change) are weighted by the scenario's task cost (:class:`~drive_il.config.TaskCost`, the cost
every report measures, :mod:`drive_il.learning.cost`; ``speed`` is its ``progress``), the planner's
own shaping terms (rear_headway, right_lane, lane_end) by :class:`~drive_il.config.CostWeights`.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from drive_il.config import CostWeights, ExpertConfig, TaskCost
from drive_il.experts.frame import LaneFrame
from drive_il.experts.lane_jumps import lane_jump_hazard
from drive_il.experts.prediction import EgoTrajectories, Traffic
from drive_il.sim.world import EGO_INDEX


@dataclass(frozen=True, eq=False)
class CostTerms:
    """Normalised cost terms of R roll-out rows, ``(R,)`` each; names match :class:`CostWeights`."""

    collision: np.ndarray
    headway: np.ndarray
    rear_headway: np.ndarray
    speed: np.ndarray
    right_lane: np.ndarray
    lane_change: np.ndarray
    comfort: np.ndarray
    lane_end: np.ndarray

    def weighted(self, weights: CostWeights, cost: TaskCost) -> dict[str, np.ndarray]:
        """Each term times its weight, in field order: the task cost's, else the planner-only one."""
        return {f.name: task_weight(f.name, weights, cost) * getattr(self, f.name) for f in fields(self)}

    def total(self, weights: CostWeights, cost: TaskCost) -> np.ndarray:
        return sum(self.weighted(weights, cost).values())


TASK_TERMS = {"collision": "collision", "headway": "headway", "speed": "progress", "comfort": "comfort",
              "lane_change": "lane_change"}  # fmt: skip
"""Planner term -> the :class:`TaskCost` weight it shares with the task cost."""


def task_weight(term: str, weights: CostWeights, cost: TaskCost) -> float:
    """The weight of planner term ``term``: the task cost's when it is a task term, else the planner's own."""
    return getattr(cost, TASK_TERMS[term]) if term in TASK_TERMS else getattr(weights, term)


def cost_terms(
    frame: LaneFrame,
    ego: EgoTrajectories,
    traffic: Traffic,
    *,
    desired_speed_mps: float,
    config: ExpertConfig,
    cost: TaskCost,
    lane_changes: np.ndarray,
) -> CostTerms:
    """Score every row; each term is normalised to about [0, 1] (module docstring)."""
    c, steps = ego.shape
    others = 1 + np.flatnonzero(_within_cost_reach(frame, ego, traffic, config, cost))
    ex, ey, ev = ego.x_m[:, :, None], ego.y_m[:, :, None], ego.v_mps[:, :, None]
    dx = traffic.x_m[:, :, others] - ex
    dy = traffic.y_m[:, :, others] - ey
    length, width = frame.length_m[others], frame.width_m[others]
    ego_length, ego_width = frame.length_m[EGO_INDEX], frame.width_m[EGO_INDEX]

    # Collision: inflated boxes overlap; the ego's footprint widens with its heading while changing lanes.
    vy = np.gradient(ego.y_m, config.budget.step_s, axis=1) if steps > 1 else np.zeros_like(ego.y_m)
    theta = np.arctan2(np.abs(vy), np.maximum(ego.v_mps, 1.0))[:, :, None]
    half_w = 0.5 * (ego_width * np.cos(theta) + ego_length * np.sin(theta) + width)
    half_l = 0.5 * (ego_length + length)
    # Predictions drift in proportion to how far a vehicle is predicted to travel; a stopped one does not.
    travelled = np.abs(traffic.x_m[:, :, others] - traffic.x_m[:, :1, others])
    margin_long = config.collision_margin_m[0] + config.margin_growth[0] * travelled
    margin_lat = config.collision_margin_m[1] + config.margin_growth[1] * travelled
    overlap = (np.abs(dx) < half_l + margin_long) & (np.abs(dy) < half_w + margin_lat)
    hit = overlap.any(axis=2)
    if config.instant_lane_changes:  # a neighbour may jump into a lane the ego straddles (SUMO)
        ego_half_w = 0.5 * (ego_width * np.cos(theta[:, :, 0]) + ego_length * np.sin(theta[:, :, 0]))
        hit |= lane_jump_hazard(
            ego.y_m,
            ego_half_w + config.collision_margin_m[1],
            traffic.y_m[:, :, others],
            np.abs(dx) < half_l + margin_long,
            lane_centres_m=frame.lane_centres_m,
            lane_width_m=frame.lane_width_m,
        )
    first = np.where(hit.any(axis=1), hit.argmax(axis=1), steps)
    collision = np.where(first < steps, 1.0 + (steps - first) / steps, 0.0)

    # Headway: bumper gap to vehicles ahead in the ego's band against min_gap + v * headway.
    band = 0.5 * frame.lane_width_m
    in_band = np.abs(dy) < band
    gap = np.abs(dx) - half_l
    ahead = in_band & (dx > 0)
    required = cost.min_gap_m + ev * cost.time_headway_s
    shortfall = np.where(ahead, _unit((required - gap) / np.maximum(required, 1e-6)), 0.0)
    headway = (shortfall.max(axis=2, initial=0.0) ** 2).mean(axis=1)

    # Rear headway: faster followers the ego's presence forces to close in.
    behind = in_band & (dx < 0)
    vf = traffic.v_mps[:, :, others]
    required_rear = cost.min_gap_m + np.maximum(vf - ev, 0.0) * 2.0 * cost.time_headway_s
    rear_short = np.where(behind, _unit((required_rear - gap) / np.maximum(required_rear, 1e-6)), 0.0)
    rear_headway = (rear_short.max(axis=2, initial=0.0) ** 2).mean(axis=1)

    speed = (np.maximum(desired_speed_mps - ego.v_mps, 0.0) / desired_speed_mps).mean(axis=1)

    centres = frame.lane_centres_m
    span = centres.max() - centres.min()
    right_lane = ((centres.max() - ego.y_m) / span).clip(0, 1).mean(axis=1) if span > 0 else np.zeros(c)

    comfort = (ego.accel_mps2**2).mean(axis=1) / 9.0

    # Lane end: time spent in a lane that stops before the segment's longest one (or before the
    # route goes on, when the lane it needs lies beyond the segment: then every end counts).
    ends = frame.lane_ends_m
    longest = max(ends.max(), frame.route_onward_m)
    nearest = np.abs(ego.y_m[:, :, None] - centres[None, None, :]).argmin(axis=2)
    lane_ends_here = ends[nearest]
    early = (lane_ends_here < longest) & (ego.x_m > lane_ends_here - 2.0 * frame.length_m[EGO_INDEX])
    lane_end = early.mean(axis=1)

    return CostTerms(
        collision=collision,
        headway=headway,
        rear_headway=rear_headway,
        speed=speed,
        right_lane=right_lane,
        lane_change=lane_changes.astype(float),
        comfort=comfort,
        lane_end=lane_end,
    )


def _within_cost_reach(
    frame: LaneFrame, ego: EgoTrajectories, traffic: Traffic, config: ExpertConfig, cost: TaskCost
):
    """``(N-1,)`` whether each other vehicle comes near enough to some candidate for a term to see it.

    A vehicle farther from every candidate, at every step, than the longest reach of a term (the
    collision margin grown over the farthest travel, the headway at the fastest ego speed, the rear
    headway to the fastest follower), plus a metre, overlaps no box and falls short of no headway:
    its entries are exactly 0 or False, and dropping it changes no number. The bound compares the
    candidates' range of positions at each step with the vehicle's, so it costs two reductions.
    """
    x = traffic.x_m[:, :, 1:]
    lo, hi = x.min(axis=0), x.max(axis=0)  # (T+1, N-1)
    distance = np.maximum(lo - ego.x_m.max(axis=0)[:, None], ego.x_m.min(axis=0)[:, None] - hi)
    travel = np.maximum(hi - x[0, :1], x[0, :1] - lo).max(initial=0.0)
    ev, vf = ego.v_mps, traffic.v_mps[:, :, 1:]
    headway = cost.time_headway_s
    reach = max(
        config.collision_margin_m[0] + config.margin_growth[0] * travel,
        cost.min_gap_m + ev.max() * headway,
        cost.min_gap_m + max(vf.max(initial=0.0) - ev.min(), 0.0) * 2.0 * headway,
    )
    half_l = 0.5 * (frame.length_m[EGO_INDEX] + frame.length_m[1:])
    return (distance < half_l + reach + 1.0).any(axis=0)


def _unit(x: np.ndarray) -> np.ndarray:
    """``x`` clipped to [0, 1]: np.clip's numbers at a fraction of its call overhead."""
    return np.minimum(np.maximum(x, 0.0), 1.0)
