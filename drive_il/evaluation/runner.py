"""The one roll-out loop: scenario + policy factory + seeds in, episode records out.

No hidden state: everything an episode depends on is an argument, RNGs are
derived from the episode seed, and :func:`run_episodes` builds its own backend.
That is what lets a process pool (and later Ray) call it per seed chunk and get
the same records as a serial run.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from dataclasses import dataclass

import numpy as np

from drive_il.config import Scenario
from drive_il.evaluation.records import EpisodeRecord, Outcome, outcome_of
from drive_il.policies.base import Observes, Policy
from drive_il.policies.registry import PolicyFactory
from drive_il.recording.writer import EpisodeInfo, LogWriter, StepLog
from drive_il.sensors import make_sensor
from drive_il.sim.backend import Backend, StepResult
from drive_il.sim.factory import make_backend
from drive_il.sim.safety import time_to_collision_s
from drive_il.sim.world import EGO_INDEX, World

SENSOR_STREAM = 1
"""Index of the sensor's RNG stream in the episode seed's :class:`numpy.random.SeedSequence`."""


def sensor_rng(seed: int) -> np.random.Generator:
    """The sensor's RNG for an episode: independent of the simulator's, reproducible from the seed."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), SENSOR_STREAM]))


@dataclass
class _Trace:
    """Per-step ego quantities accumulated while driving."""

    time_s: list[float]
    position_m: list[np.ndarray]
    speed_mps: list[float]
    lane_segment: list[int]
    lane_index: list[int]
    ttc_s: list[float]
    offroad: list[bool]

    @classmethod
    def start(cls) -> _Trace:
        return cls([], [], [], [], [], [], [])

    def add(self, world: World, segment_ids: dict[str, int]) -> None:
        v = world.vehicles
        lane = world.lanes[v.lane_id[EGO_INDEX]] if v.lane_id[EGO_INDEX] >= 0 else None
        self.time_s.append(world.time_s)
        self.position_m.append(v.position_m[EGO_INDEX].copy())
        self.speed_mps.append(float(v.speed_mps[EGO_INDEX]))
        self.lane_segment.append(segment_ids.setdefault(lane.segment, len(segment_ids)) if lane else -1)
        self.lane_index.append(lane.index_in_segment if lane else -1)
        self.ttc_s.append(0.0 if v.crashed[EGO_INDEX] else time_to_collision_s(world))
        self.offroad.append(not bool(v.on_road[EGO_INDEX]))


@dataclass(frozen=True)
class Recording:
    """Where and how :func:`run_episode` records: the log, who labels, which DAgger round."""

    log: LogWriter
    labeler: Policy | None = None
    """Queried on every visited state (the expert); None leaves states unlabelled."""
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
    drives, so any log is training data) and the labeler's action for the visited state.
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
    world = backend.reset(seed, ego_driver=policy.driver)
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
    trace, segments = _Trace.start(), {}
    trace.add(world, segments)
    rewards, decision_ms, events = [], [], []
    outcome, error = Outcome.TIME_LIMIT, ""
    while True:
        vector = sensor.observe(world) if sensor is not None else None
        if policy.observes is Observes.NOTHING:
            action, elapsed_ms = None, float("nan")
        else:
            observation = {
                Observes.SENSOR: vector,
                Observes.SIMULATOR: backend,
                Observes.SENSOR_AND_WORLD: (vector, world),
                Observes.SENSOR_AND_SIMULATOR: (vector, backend),
            }.get(policy.observes, world)
            start = time.perf_counter()
            action = policy.act(observation)
            elapsed_ms = (time.perf_counter() - start) * 1e3
        label, plan = _label(policy, labeler, action, world)
        try:
            result: StepResult = backend.step(action)
        except TypeError:  # a policy returned the wrong kind of action: a bug, not a simulator failure
            raise
        except Exception as exc:  # a simulator failure ends this episode, not the run
            outcome, error = Outcome.ERROR, f"{type(exc).__name__}: {exc}"
            break
        if recording is not None:
            driver, reason = policy.control()
            recording.log.step(
                StepLog(
                    world=world,
                    observation=vector,
                    label=label,
                    executed=result.executed,
                    driver=driver,
                    reason=reason,
                    plan=plan,
                    reward=result.reward,
                    cost_to_go=getattr(policy, "cost_to_go", None),
                    rollout_steps=getattr(policy, "last_rollout_steps", 0),
                )
            )
        world = result.world
        if on_state is not None:
            on_state(backend)
        trace.add(world, segments)
        rewards.append(result.reward)
        decision_ms.append(elapsed_ms)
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
        reward=np.asarray(rewards, np.float64),
        decision_ms=np.asarray(decision_ms, np.float64),
        events=tuple(events),
        error=error,
    )
    if recording is not None:
        recording.log.end_episode(world, record)
    return record


def _label(policy: Policy, labeler: Policy | None, action, world: World):
    """The labeler's action and plan for ``world`` (reusing the policy's when it is the labeler)."""
    if labeler is None:
        return None, None
    own = getattr(policy, "labelled", None)  # a mixture that already asked the expert this step
    if own is not None:
        return own
    if labeler is not policy:
        action = labeler.act(world)
    return action, getattr(labeler, "last_plan", None)


def rollout_pool(workers: int) -> ProcessPoolExecutor:
    """A process pool to share across a job's roll-outs (``pool=`` of :func:`run_episodes` and friends).

    Spawned, not forked (torch and the simulators hold threads); each worker imports torch and
    the simulator once, about 2.3 s, instead of once per evaluation or DAgger round.
    """
    return ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"))


@contextlib.contextmanager
def executor(pool: Executor | None, workers: int) -> Iterator[Executor]:
    """``pool`` if the caller shares one, else a fresh :func:`rollout_pool` closed on exit."""
    if pool is not None:
        yield pool
        return
    with rollout_pool(workers) as own:
        yield own


def run_episodes(
    scenario: Scenario,
    policy_factory: PolicyFactory,
    seeds: Sequence[int] | Iterable[int],
    *,
    workers: int = 1,
    on_episode: Callable[[EpisodeRecord], None] | None = None,
    pool: Executor | None = None,
) -> list[EpisodeRecord]:
    """Drive one episode per seed and return the records in seed order.

    With ``workers > 1`` the seeds are spread over a process pool (one simulator per
    process, as libsumo requires), ``pool`` when given; every episode depends only on its
    seed, so the records equal a serial run's. ``policy_factory`` must then be picklable.
    """
    seeds = [int(s) for s in seeds]
    if workers <= 1 or len(seeds) <= 1:
        return _run_serial(scenario, policy_factory, seeds, on_episode)
    with executor(pool, min(workers, len(seeds))) as pool:
        futures = {pool.submit(_run_serial, scenario, policy_factory, [seed], None): seed for seed in seeds}
        by_seed: dict[int, EpisodeRecord] = {}
        for future in as_completed(futures):
            (record,) = future.result()
            by_seed[futures[future]] = record
            if on_episode is not None:
                on_episode(record)
    return [by_seed[seed] for seed in seeds]


def _run_serial(
    scenario: Scenario,
    policy_factory: PolicyFactory,
    seeds: list[int],
    on_episode: Callable[[EpisodeRecord], None] | None,
) -> list[EpisodeRecord]:
    policy = policy_factory(scenario)
    records = []
    with make_backend(scenario) as backend:
        for seed in seeds:
            record = run_episode(backend, scenario, policy, seed)
            records.append(record)
            if on_episode is not None:
                on_episode(record)
    return records
