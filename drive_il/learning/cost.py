"""The task cost, computed from recorded steps: what the expert minimises and every report calls cost.

The scenario's ``cost:`` section (:class:`~drive_il.config.TaskCost`, its docstring gives the
terms) defines it once; this module prices T decisions from the T+1 ego facts a record (or an
AggreVaTe roll-out's :class:`~drive_il.rollout.episode.EgoTrace`) holds:

    c_t = (progress * p_t + headway * h_t + comfort * a_t + lane_change * l_t + lane_offset * o_t) / collision

each term in [0, 1] and read from the world after decision t (the acceleration and the lane
change between the worlds before and after it), so that c_t is in [0, 1). A collision is
absorbing: the decision that collides and every decision left until the horizon cost 1, the
most a step can. Without that, crashing early would be *cheap* (fewer steps to pay for), the
wrong way round. Episodes that end for another reason (time limit, task done) pay nothing
afterwards. AggreVaTe's cost-to-go, the horizon experiment's J(student) - J(expert), the
Scheffé selection's ranking, the budget experiment's cost and the gymnasium env's reward
(its negation) all come from here, in the same units.

The planner scores its predicted futures with the same weights and normalisations
(:mod:`drive_il.experts.costs`): the same numbers, up to the collision weight's scale.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Protocol

import numpy as np

from drive_il.config import Scenario, TaskCost
from drive_il.config_cost import COMFORT_SCALE_MPS2
from drive_il.evaluation.records import EpisodeRecord


@dataclass(frozen=True, eq=False)
class TaskTerms:
    """The task cost's terms of T decisions, ``(T,)`` each in [0, 1]; names match :class:`TaskCost`'s weights."""

    progress: np.ndarray
    headway: np.ndarray
    comfort: np.ndarray
    lane_change: np.ndarray
    lane_offset: np.ndarray

    def costs(self, cost: TaskCost) -> np.ndarray:
        """``(T,)`` c_t: the weighted sum over the collision weight, in [0, 1)."""
        return sum(getattr(cost, f.name) * getattr(self, f.name) for f in fields(self)) / cost.collision


def task_terms(
    *,
    time_s: np.ndarray,
    speed_mps: np.ndarray,
    gap_ahead_m: np.ndarray,
    lane_offset: np.ndarray,
    lane_segment: np.ndarray,
    lane_index: np.ndarray,
    cost: TaskCost,
    desired_speed_mps: float,
) -> TaskTerms:
    """The terms of T decisions from ``(T+1,)`` ego facts (the initial world, then one per decision).

    ``gap_ahead_m`` is ``inf`` without a vehicle ahead; ``lane_offset`` is offset over lane width;
    a lane change is a new ``lane_index`` within the same ``lane_segment`` (a new segment is the
    road going on, not a change). NaN facts (a world that never was) cost nothing.
    """
    v = np.asarray(speed_mps, np.float64)
    after = v[1:]
    progress = np.maximum(desired_speed_mps - after, 0.0) / desired_speed_mps
    required = cost.min_gap_m + after * cost.time_headway_s
    gap = np.asarray(gap_ahead_m, np.float64)[1:]
    with np.errstate(invalid="ignore", divide="ignore"):
        short = np.where(np.isfinite(gap), (required - gap) / np.maximum(required, 1e-6), 0.0)
        dt = np.diff(np.asarray(time_s, np.float64))
        accel = np.where(dt > 0, np.diff(v) / np.where(dt > 0, dt, 1.0), 0.0)
    headway = np.clip(short, 0.0, 1.0) ** 2
    comfort = np.minimum((accel / COMFORT_SCALE_MPS2) ** 2, 1.0)
    segment, index = np.asarray(lane_segment), np.asarray(lane_index)
    lane_change = ((index[1:] != index[:-1]) & (segment[1:] == segment[:-1])).astype(np.float64)
    lane_offset = np.minimum(np.asarray(lane_offset, np.float64)[1:] ** 2, 1.0)
    return TaskTerms(
        progress=np.nan_to_num(progress),
        headway=np.nan_to_num(headway),
        comfort=np.nan_to_num(comfort),
        lane_change=lane_change,
        lane_offset=np.nan_to_num(lane_offset),
    )


class EgoFacts(Protocol):
    """T+1 ego facts per field (arrays or lists): an :class:`EpisodeRecord` or an ``EgoTrace``."""

    time_s: np.ndarray | list[float]
    speed_mps: np.ndarray | list[float]
    gap_ahead_m: np.ndarray | list[float]
    lane_offset: np.ndarray | list[float]
    lane_segment: np.ndarray | list[int]
    lane_index: np.ndarray | list[int]


def step_costs(facts: EgoFacts, scenario: Scenario) -> np.ndarray:
    """``(T,)`` c_t of the T decisions behind ``facts``, priced with ``scenario``'s cost section.

    Collisions are not in it: :func:`horizon_cost` adds them."""
    return task_terms(
        time_s=np.asarray(facts.time_s),
        speed_mps=np.asarray(facts.speed_mps),
        gap_ahead_m=np.asarray(facts.gap_ahead_m),
        lane_offset=np.asarray(facts.lane_offset),
        lane_segment=np.asarray(facts.lane_segment),
        lane_index=np.asarray(facts.lane_index),
        cost=scenario.cost,
        desired_speed_mps=scenario.desired_speed_mps,
    ).costs(scenario.cost)


def step_rewards(facts: EgoFacts, scenario: Scenario, *, collided: bool) -> np.ndarray:
    """``(T,)`` the gymnasium environment's rewards of the T decisions behind ``facts``: the task cost
    negated, -1 for the decision that collides (``collided``: the episode ended in a collision)."""
    costs = step_costs(facts, scenario).copy()
    if collided and len(costs):
        costs[-1] = 1.0
    return -costs


def horizon_cost(costs: np.ndarray, *, collided: bool, horizon_steps: int) -> float:
    """Summed cost over ``horizon_steps`` decisions of per-decision ``costs`` ``(T,)``.

    ``collided``: the last decision collided, so it and every missing step to the horizon cost 1
    (a collision after the horizon is not seen).
    """
    c = np.asarray(costs, np.float64)[:horizon_steps].copy()
    if collided and 0 < len(costs) <= horizon_steps:
        c[-1] = 1.0
        return float(c.sum() + horizon_steps - len(c))
    return float(c.sum())


def episode_cost(record: EpisodeRecord, scenario: Scenario, *, horizon_steps: int) -> float:
    """J of one driven episode over ``horizon_steps`` decisions: :func:`horizon_cost` of its step costs."""
    return horizon_cost(step_costs(record, scenario), collided=record.collided, horizon_steps=horizon_steps)
