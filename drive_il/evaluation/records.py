"""What one driven episode leaves behind for metrics: compact per-step arrays about the ego."""

from __future__ import annotations

import enum
from collections.abc import Sequence
from dataclasses import dataclass, fields

import numpy as np

from drive_il.sim.backend import Event, EventKind


class Outcome(enum.StrEnum):
    """How an episode ended."""

    COLLISION = "collision"
    TIME_LIMIT = "time_limit"
    TASK_END = "task_end"
    ERROR = "error"
    """The simulator refused (a BackendError); the episode is kept with the reason so a run is never lost
    to one failure. It says nothing about driving: every rate leaves it out (:func:`completed`)."""


TERMINAL_OUTCOMES = frozenset({Outcome.COLLISION, Outcome.TASK_END})
"""Outcomes after which the MDP has no next state (a gymnasium termination, a Minari ``terminations``
flag); an episode that ended otherwise (the clock, the ego driving off the end of the network) is
truncated: more road or more time would have meant more driving."""


def outcome_of(events: tuple[Event, ...]) -> Outcome:
    """The outcome implied by the last step's events (collision wins over anything else)."""
    kinds = {e.kind for e in events}
    if EventKind.COLLISION in kinds:
        return Outcome.COLLISION
    if EventKind.TASK_END in kinds:
        return Outcome.TASK_END
    return Outcome.TIME_LIMIT


@dataclass(frozen=True, eq=False)
class EpisodeRecord:
    """One episode of T decision steps, seen from the ego.

    Arrays indexed by decision step hold T+1 rows (the initial world, then one per
    step); per-action arrays hold T rows.

    Attributes:
        scenario, policy: names.
        seed: the episode's seed.
        decision_dt_s: simulated time between decisions [s].
        outcome: how it ended.
        time_s: ``(T+1,)`` simulation time [s].
        position_m: ``(T+1, 2)`` ego position [m].
        speed_mps: ``(T+1,)`` ego speed [m/s].
        lane_segment: ``(T+1,)`` int, road segment id of the ego's lane (lanes side by side share one).
        lane_index: ``(T+1,)`` int, ego's lateral lane position within the segment.
        ttc_s: ``(T+1,)`` time-to-collision to the vehicle ahead, capped [s].
        offroad: ``(T+1,)`` bool.
        gap_ahead_m: ``(T+1,)`` bumper gap to the vehicle ahead in the ego's lane, ``inf`` when none [m].
        lane_offset: ``(T+1,)`` the ego's offset from its lane's centre over the lane's width.
        reward: ``(T,)`` the backend's reward (reference only: the task cost is :mod:`drive_il.learning.cost`).
        decision_ms: ``(T,)`` wall time the policy took to decide [ms]; NaN when the simulator decided.
        events: every event of the episode.
        error: the failure message when ``outcome`` is ERROR.
        destination: the node the ego's route led to (``road.ego_destination``), empty when none.
    """

    scenario: str
    policy: str
    seed: int
    decision_dt_s: float
    outcome: Outcome
    time_s: np.ndarray
    position_m: np.ndarray
    speed_mps: np.ndarray
    lane_segment: np.ndarray
    lane_index: np.ndarray
    ttc_s: np.ndarray
    offroad: np.ndarray
    gap_ahead_m: np.ndarray
    lane_offset: np.ndarray
    reward: np.ndarray
    decision_ms: np.ndarray
    events: tuple[Event, ...] = ()
    error: str = ""
    destination: str = ""

    def __post_init__(self) -> None:
        steps = self.reward.shape[0]
        for f in fields(self):
            value = getattr(self, f.name)
            if not isinstance(value, np.ndarray):
                continue
            expected = steps if f.name in ("reward", "decision_ms") else steps + 1
            if value.shape[0] != expected:
                raise ValueError(f"EpisodeRecord.{f.name}: expected {expected} rows, got {value.shape[0]}")

    @property
    def steps(self) -> int:
        return int(self.reward.shape[0])

    @property
    def collided(self) -> bool:
        return self.outcome is Outcome.COLLISION

    @property
    def started(self) -> bool:
        """False for an episode whose reset failed (:func:`failed_at_reset`): it has no world and no log entry."""
        return not (self.outcome is Outcome.ERROR and bool(np.isnan(self.position_m[0]).all()))


def completed(records: Sequence[EpisodeRecord]) -> list[EpisodeRecord]:
    """The episodes that were driven to an end: what every rate and mean is over (error episodes are not)."""
    return [r for r in records if r.outcome is not Outcome.ERROR]


def error_reason(exc: BaseException) -> str:
    """The one-line reason an error episode keeps: the exception's kind and its first line."""
    lines = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {lines[0] if lines else '(no message)'}"


def failed_at_reset(
    scenario: str, policy: str, seed: int, decision_dt_s: float, exc: BaseException
) -> EpisodeRecord:
    """An error episode that never started: no world, so one row of NaN keeps the record's shape."""
    nan = np.full(1, np.nan)
    return EpisodeRecord(
        scenario=scenario,
        policy=policy,
        seed=seed,
        decision_dt_s=decision_dt_s,
        outcome=Outcome.ERROR,
        time_s=np.zeros(1),
        position_m=np.full((1, 2), np.nan),
        speed_mps=nan,
        lane_segment=np.full(1, -1, np.int32),
        lane_index=np.full(1, -1, np.int32),
        ttc_s=nan.copy(),
        offroad=np.zeros(1, bool),
        gap_ahead_m=nan.copy(),
        lane_offset=nan.copy(),
        reward=np.zeros(0),
        decision_ms=np.zeros(0),
        error=error_reason(exc),
    )
