"""The one episode loop: scenario + policy + seed in, one episode record (and optionally its log) out.

No hidden state: everything an episode depends on is an argument and the RNGs are derived
from the episode seed, which is what lets a process pool or a Ray actor drive any seed and
get the records a serial run gets. Each step the loop asks the policy for its
:class:`~drive_il.rollout.decision.Decision` and reads everything it records from it.

Faults are told apart by their kind. A :class:`~drive_il.errors.BackendError` (the simulator
refused: SUMO could not load the episode, the ego found no gap to enter) at the reset or at a
step ends *that* episode as ``Outcome.ERROR`` with its reason, and the job goes on (the
runner stops it after ``max_consecutive_errors`` in a row, :mod:`.faults`). Anything else
is a bug and propagates: a bug turned into an error episode would read as a quiet world.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from drive_il.config import Scenario
from drive_il.errors import BackendError
from drive_il.evaluation.records import EpisodeRecord, Outcome, error_reason, failed_at_reset, outcome_of
from drive_il.policies.base import Observes, Policy
from drive_il.recording.writer import EpisodeInfo, LogWriter, StepLog
from drive_il.rollout.decision import Decision, Label, Query
from drive_il.sensors import make_sensor
from drive_il.sim.backend import Backend, StepResult
from drive_il.sim.safety import gap_ahead_m, lane_offset_ratio, time_to_collision_s
from drive_il.sim.world import EGO_INDEX, World

SENSOR_STREAM = 1
"""Index of the sensor's RNG stream in the episode seed's :class:`numpy.random.SeedSequence`."""


def sensor_rng(seed: int) -> np.random.Generator:
    """The sensor's RNG for an episode: independent of the simulator's, reproducible from the seed."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), SENSOR_STREAM]))


@dataclass
class EgoTrace:
    """Per-step ego quantities accumulated while driving: the record's arrays, and the task cost's facts
    (:func:`drive_il.learning.cost.step_costs` prices an episode or an AggreVaTe roll-out from one)."""

    time_s: list[float]
    position_m: list[np.ndarray]
    speed_mps: list[float]
    lane_segment: list[int]
    lane_index: list[int]
    ttc_s: list[float]
    offroad: list[bool]
    gap_ahead_m: list[float]
    lane_offset: list[float]

    segment_ids: dict[str, int] = field(default_factory=dict)
    """Road segment name to its number in ``lane_segment``, in the order the ego reached them."""

    @classmethod
    def start(cls) -> EgoTrace:
        return cls([], [], [], [], [], [], [], [], [])

    def add(self, world: World) -> None:
        v = world.vehicles
        lane = world.lanes[v.lane_id[EGO_INDEX]] if v.lane_id[EGO_INDEX] >= 0 else None
        self.time_s.append(world.time_s)
        self.position_m.append(v.position_m[EGO_INDEX].copy())
        self.speed_mps.append(float(v.speed_mps[EGO_INDEX]))
        ids = self.segment_ids
        self.lane_segment.append(ids.setdefault(lane.segment, len(ids)) if lane else -1)
        self.lane_index.append(lane.index_in_segment if lane else -1)
        self.ttc_s.append(0.0 if v.crashed[EGO_INDEX] else time_to_collision_s(world))
        self.offroad.append(not bool(v.on_road[EGO_INDEX]))
        self.gap_ahead_m.append(gap_ahead_m(world))
        self.lane_offset.append(lane_offset_ratio(world))


@dataclass(frozen=True)
class Recording:
    """Where and how :func:`run_episode` records: the log, who labels, which DAgger round."""

    log: LogWriter
    labeler: Policy | None = None
    """Asked for every visited state whose decision carries no label (the expert); None leaves those unlabelled."""
    round: int = 0
    beta: float = 1.0


def run_episode(
    backend: Backend,
    scenario: Scenario,
    policy: Policy,
    seed: int,
    *,
    recording: Recording | None = None,
    on_state: Callable[[Backend], None] | None = None,
) -> EpisodeRecord:
    """Drive one episode of ``scenario`` from ``seed`` with ``policy`` on ``backend``.

    With ``recording``, every step also goes to the log with the student's observation (whoever
    drives, so any log is training data) and the expert's label for the visited state.
    ``on_state`` sees the backend after the reset and after every step (to render frames, say).
    """
    needs_sensor = (
        policy.observes in (Observes.SENSOR, Observes.SENSOR_AND_WORLD, Observes.SENSOR_AND_SIMULATOR)
        or recording is not None
    )
    sensor = make_sensor(scenario.sensor) if needs_sensor else None
    if sensor is not None:
        sensor.reset(sensor_rng(seed))
    policy.reset(seed=seed)
    labeler = recording.labeler if recording is not None else None
    if labeler is not None and labeler is not policy:
        labeler.reset(seed=seed)
    try:
        world = backend.reset(seed, ego_driver=policy.driver)
    except BackendError as exc:
        return failed_at_reset(scenario.name, policy.name, int(seed), backend.decision_dt_s, exc)
    if on_state is not None:
        on_state(backend)
    if recording is not None:
        recording.log.start_episode(
            EpisodeInfo(
                seed=int(seed),
                policy=policy.name,
                ego_driver=policy.driver,
                labeler=labeler.name if labeler is not None else "",
                round=recording.round,
                beta=recording.beta,
            ),
            world,
        )
    trace = EgoTrace.start()
    trace.add(world)
    rewards, decision_ms, events = [], [], []
    outcome, error = Outcome.TIME_LIMIT, ""
    while True:
        vector = sensor.observe(world) if sensor is not None else None
        observation = {
            Observes.SENSOR: vector,
            Observes.SIMULATOR: backend,
            Observes.SENSOR_AND_WORLD: (vector, world),
            Observes.SENSOR_AND_SIMULATOR: (vector, backend),
            Observes.NOTHING: None,
        }.get(policy.observes, world)
        try:  # a planner on a clone meets the simulator too
            decision = policy.decide(observation)
            label = _label(decision, labeler, world)
            result: StepResult = backend.step(decision.action)
        except BackendError as exc:  # the simulator refused: this episode ends, the run goes on
            outcome, error = Outcome.ERROR, error_reason(exc)
            break
        if recording is not None:
            recording.log.step(_step_log(world, vector, decision, label, result))
        world = result.world
        if on_state is not None:
            on_state(backend)
        trace.add(world)
        rewards.append(result.reward)
        decision_ms.append(decision.decision_ms)
        events.extend(result.events)
        if result.done:
            outcome = outcome_of(result.events)
            break
    record = EpisodeRecord(
        scenario=scenario.name,
        policy=policy.name,
        seed=int(seed),
        decision_dt_s=backend.decision_dt_s,
        outcome=outcome,
        time_s=np.asarray(trace.time_s, np.float64),
        position_m=np.asarray(trace.position_m, np.float64).reshape(-1, 2),
        speed_mps=np.asarray(trace.speed_mps, np.float64),
        lane_segment=np.asarray(trace.lane_segment, np.int32),
        lane_index=np.asarray(trace.lane_index, np.int32),
        ttc_s=np.asarray(trace.ttc_s, np.float64),
        offroad=np.asarray(trace.offroad, bool),
        gap_ahead_m=np.asarray(trace.gap_ahead_m, np.float64),
        lane_offset=np.asarray(trace.lane_offset, np.float64),
        reward=np.asarray(rewards, np.float64),
        decision_ms=np.asarray(decision_ms, np.float64),
        events=tuple(events),
        error=error,
        destination=_destination(scenario),
    )
    if recording is not None:
        recording.log.end_episode(world, record)
    return record


def _destination(scenario: Scenario) -> str:
    """The node the scenario routes the ego to, empty when it sets none."""
    road = scenario.road
    return (road.ego_destination or "") if road is not None else ""


def _label(decision: Decision, labeler: Policy | None, world: World) -> Label | None:
    """The expert's label for ``world``: the decision's own when the policy already asked, else the labeler's;
    none when the policy chose not to ask (``Query.SKIPPED``: the expert is not run there either)."""
    if labeler is None or decision.query is Query.SKIPPED:
        return None
    if decision.label is not None:
        return decision.label
    return labeler.choose(world).label


def _step_log(
    world: World, vector: np.ndarray, decision: Decision, label: Label | None, result: StepResult
) -> StepLog:
    cost = decision.cost_to_go
    return StepLog(
        world=world,
        observation=vector,
        label=label.action if label is not None else None,
        executed=result.executed,
        driver=decision.driver,
        reason=decision.reason,
        query=decision.query.value,
        plan=label.plan if label is not None else None,
        reward=result.reward,
        cost_to_go=cost.costs if cost is not None else None,
        rollout_steps=cost.rollout_steps if cost is not None else 0,
        substeps=result.substeps,
    )
