"""The planner's candidate ego motions: every sequence of ``depth`` meta-actions, driven as highway-env drives them.

Candidates that share their first ``j`` meta-actions drive the same until the ``j``-th manoeuvre
boundary, and many sequences are one motion: LANE_LEFT in the leftmost lane is IDLE, so is FASTER
at the top speed, and after that the two candidates see the same road. So the roll-out does not
carry ``5**depth`` rows from the start. It starts from one row, and at each of the first ``depth``
boundaries every row forks into its distinct children, one per (target speed, target lane) that
the five meta-actions reach from it; :attr:`MetaActionController.rows` says which row drives each
sequence. On ``highway`` that is about 3.5, 13 and 51 rows instead of 125. Every row holds what
its candidates would have computed on their own, number for number, so the plans are the same to
the bit as with one row per sequence.
"""

from __future__ import annotations

import itertools
from typing import Protocol

import numpy as np

from drive_il.config import ExpertConfig, TaskCost
from drive_il.sim.actions import MetaAction

PREFERENCE = (
    MetaAction.IDLE,
    MetaAction.FASTER,
    MetaAction.SLOWER,
    MetaAction.LANE_LEFT,
    MetaAction.LANE_RIGHT,
)
"""Candidate order: among equal costs the earliest wins, so keeping the lane is preferred."""
_CHOICES = np.array([int(a) for a in PREFERENCE])


class Road(Protocol):
    """What the candidates need of the planner's frame: how many lanes lie side by side."""

    @property
    def lanes(self) -> int: ...


def speed_index(v_mps: np.ndarray, speeds: np.ndarray) -> np.ndarray:
    """Index of the nearest target speed: highway-env's ``speed_to_index`` on its uniform grids."""
    return np.abs(np.asarray(v_mps, float)[..., None] - speeds).argmin(axis=-1)


def meta_action_sequences(depth: int) -> np.ndarray:
    """Every sequence of ``depth`` meta-actions, ``(5**depth, depth)`` int, in preference order."""
    return np.array(list(itertools.product(_CHOICES.tolist(), repeat=depth)), dtype=int)


class MetaActionController:
    """Candidate egos driven the way highway-env's ``MDPVehicle`` executes meta-actions.

    At each manoeuvre boundary a candidate applies the next action of its sequence; past the
    sequence it follows a reactive tail (SLOWER when its headway is short, back to its cruise
    speed when the road clears), a stand-in for the replanning that will really happen.
    Between boundaries the speed tracks the target with a first-order lag, ignoring leaders,
    exactly as the simulated vehicle does.

    The arrays hold one entry per row of the roll-out, not per sequence: see the module docstring
    and :meth:`fork`.
    """

    def __init__(
        self,
        frame: Road,
        depth: int,
        *,
        target_speeds: np.ndarray,
        current_target_speed: float,
        current_target_lane: int,
        boundary_every: int,
        accel_limit_mps2: float,
        tail_floor_mps: float,
        config: ExpertConfig,
        cost: TaskCost | None = None,
    ) -> None:
        """``cost``: the task cost whose headway the reactive tail keeps (None: the default section)."""
        self.depth = depth
        self.tail_floor = tail_floor_mps
        self.speeds = target_speeds
        self.v_target = np.array([current_target_speed], dtype=float)
        self.cruise = self.v_target.copy()
        self.lane = np.array([current_target_lane], dtype=int)
        self._rows = np.zeros(1, dtype=int)
        """Row that drives each sequence of the meta-actions applied so far, in preference order."""
        self._applied = 0
        self.lanes = frame.lanes
        self.every = max(1, boundary_every)
        self.accel_limit = accel_limit_mps2
        self.config = config
        self.cost = cost or TaskCost()

    @property
    def rows(self) -> np.ndarray:
        """``(5**depth,)`` the row that drives each sequence (in :func:`meta_action_sequences` order).

        Sequences that differ only in actions the horizon ends before share a row too.
        """
        return np.repeat(self._rows, _CHOICES.shape[0] ** (self.depth - self._applied))

    def fork(self, k: int, v: np.ndarray) -> np.ndarray | None:
        """At the first ``depth`` boundaries, fork every row; the parent of each new row, else None.

        ``v`` is each row's speed now. Children of one row that reach the same targets are one
        row (the first of them in preference order): their states are equal now and their targets
        from here on, so they would compute the same numbers.
        """
        if k % self.every or k // self.every >= self.depth:
            return None
        parents, branches = self.v_target.shape[0], _CHOICES.shape[0]
        parent = np.repeat(np.arange(parents), branches)
        v_target, lane = self._apply(
            np.tile(_CHOICES, parents), v[parent], self.v_target[parent], self.lane[parent]
        )
        vt, ln = v_target.reshape(parents, branches), lane.reshape(parents, branches)
        same = (vt[:, :, None] == vt[:, None, :]) & (ln[:, :, None] == ln[:, None, :])
        first = (np.arange(parents)[:, None] * branches + same.argmax(axis=2)).ravel()
        keep = first == np.arange(first.shape[0])
        row_of_child = (np.cumsum(keep) - 1)[first]
        self._rows = row_of_child[(self._rows[:, None] * branches + np.arange(branches)).ravel()]
        self._applied += 1
        self.v_target, self.lane = v_target[keep], lane[keep]
        self.cruise = self.v_target.copy()
        return parent[keep]

    def accelerate(self, k: int, v: np.ndarray, gap_m: np.ndarray, v_lead: np.ndarray) -> np.ndarray:
        if k % self.every == 0 and k // self.every >= self.depth:
            self._tail(v, gap_m)
        # np.minimum/np.maximum: np.clip's numbers at a fraction of its call overhead.
        return np.minimum(
            np.maximum((self.v_target - v) / self.config.speed_tau_s, -self.accel_limit), self.accel_limit
        )

    def _apply(
        self, act: np.ndarray, v: np.ndarray, v_target: np.ndarray, lane: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Targets after meta-actions ``act`` from speeds ``v`` and targets ``v_target``, ``lane``."""
        idx = speed_index(v, self.speeds)
        top = len(self.speeds) - 1
        faster, slower = self.speeds[np.minimum(idx + 1, top)], self.speeds[np.maximum(idx - 1, 0)]
        v_target = np.where(act == MetaAction.FASTER, faster, v_target)
        v_target = np.where(act == MetaAction.SLOWER, slower, v_target)
        lane = np.where(act == MetaAction.LANE_LEFT, np.maximum(lane - 1, 0), lane)
        lane = np.where(act == MetaAction.LANE_RIGHT, np.minimum(lane + 1, self.lanes - 1), lane)
        return v_target, lane

    def _tail(self, v: np.ndarray, gap_m: np.ndarray) -> None:
        headway = self.cost.min_gap_m + v * self.cost.time_headway_s
        # Below the floor (the lowest cruise speed) the tail only brakes in an emergency: a
        # replanner would change lanes first, and a pessimistic tail would undervalue every plan.
        slower = (gap_m < 1.5 * headway) & ((self.v_target > self.tail_floor) | (gap_m < 0.5 * headway))
        faster = (gap_m > 3.0 * headway) & (self.v_target < self.cruise)
        idle = int(MetaAction.IDLE)
        act = np.where(slower, int(MetaAction.SLOWER), np.where(faster, int(MetaAction.FASTER), idle))
        self.v_target, self.lane = self._apply(act, v, self.v_target, self.lane)
