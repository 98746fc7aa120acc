"""Write episodes to MCAP as they are driven; every finished episode is on disk before the next starts.

One file per run. Each step writes its own topics (see :data:`Topic`); each
episode ends with its ``EpisodeEnd`` and ``EpisodeSamples`` messages, after
which the chunk in progress is closed, flushed and fsynced. A process killed
at any moment therefore loses at most the episode it was driving: the file
lacks only its summary, which ``drive-il logs recover`` rebuilds.

Timestamps (``log_time``) are integer nanoseconds of *simulation* time on one
timeline for the whole file: each episode starts one second after the previous
one ended, so Foxglove plays the episodes one after another.
"""

from __future__ import annotations

import enum
import glob
import json
import os
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from mcap.well_known import MessageEncoding
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter
from mcap_protobuf.schema import register_schema

from drive_il import __version__
from drive_il.config import Scenario
from drive_il.errors import DriveILError
from drive_il.evaluation.metrics import episode_progress_m
from drive_il.evaluation.records import EpisodeRecord
from drive_il.experts.planner import Plan
from drive_il.jobs import files
from drive_il.recording import codec, sumo_inputs
from drive_il.recording.scene import ego_transform, scene_update
from drive_il.recording.schema import SCHEMA_VERSION, message_class
from drive_il.rollout.decision import Driver
from drive_il.sensors.spec import FeatureSpec
from drive_il.sim.actions import Action, ContinuousAction, MetaAction
from drive_il.sim.backend import EgoDriver
from drive_il.sim.world import World

METADATA_NAME = "drive_il"
PROFILE = "drive_il"


def part_path(stem: Path, k: int) -> Path:
    """Where part ``k`` of a log written by several workers goes: ``<stem>_part<k>.mcap`` beside ``stem``."""
    return stem.with_name(f"{stem.stem}_part{k}.mcap")


def existing_parts(stem: Path) -> list[Path]:
    """The :func:`part_path` files of ``stem`` that exist, in part order (part2 before part10)."""
    if not stem.parent.is_dir():
        return []
    found = stem.parent.glob(f"{glob.escape(stem.stem)}_part*.mcap")
    return sorted(found, key=lambda p: (len(p.name), p.name))


EPISODE_GAP_NS = 1_000_000_000


class Topic(enum.StrEnum):
    EPISODE_START = "/drive_il/episode/start"
    EPISODE_END = "/drive_il/episode/end"
    EPISODE_SAMPLES = "/drive_il/episode/samples"
    ROAD = "/drive_il/road"
    WORLD = "/drive_il/world"
    SUBSTEP_WORLD = "/drive_il/substep_world"
    """The worlds after each physics step of a decision but its last (``StepLog.substeps``), only
    in logs recorded with sub-steps (the report's clip logs); ``World`` messages with ``physics_step``."""
    OBSERVATION = "/drive_il/observation"
    EXPERT_LABEL = "/drive_il/expert_label"
    EXECUTED_ACTION = "/drive_il/executed_action"
    CONTROL = "/drive_il/control"
    EXPERT_PLAN = "/drive_il/expert_plan"
    REWARD = "/drive_il/reward"
    COST_TO_GO = "/drive_il/cost_to_go"
    SCENE = "/foxglove/scene"
    EGO_FRAME = "/foxglove/ego"
    """The ego's pose as a ``foxglove.FrameTransform`` (map -> ego), written with the scene."""


@dataclass(frozen=True)
class EpisodeInfo:
    """What is known when an episode starts."""

    seed: int
    policy: str
    ego_driver: EgoDriver
    labeler: str
    round: int = 0
    beta: float = 1.0


@dataclass(frozen=True, eq=False)
class StepLog:
    """One decision step as recorded.

    Attributes:
        world: the privileged state the decision was made in.
        observation: the student's sensor output for that state, float32 ``spec.shape``.
        label: the expert's action for that state (None when nobody labelled it).
        executed: the action that ran.
        driver: who produced ``executed``.
        reason: why that driver drove (a takeover reason; empty when not applicable).
        query: whether and why the expert was asked to label the state (a ``Query`` value: ``skipped``
            steps have no label; empty when the policy did not choose).
        plan: the expert's plan for the state, when the expert planned.
        reward: the backend's reward for the step (reference only).
        weight: the sample's training weight.
        cost_to_go: AggreVaTe's estimated cost of each meta-action at this state (None: not estimated).
        rollout_steps: simulator steps the estimate cost.
        substeps: the worlds the step's physics passed through before its next world
            (:attr:`~drive_il.sim.backend.StepResult.substeps`); empty unless they were asked for.
    """

    world: World
    observation: np.ndarray
    label: Action | None
    executed: Action
    driver: Driver
    reason: str
    plan: Plan | None
    reward: float
    query: str = ""
    weight: float = 1.0
    cost_to_go: np.ndarray | None = None
    rollout_steps: int = 0
    substeps: tuple[World, ...] = ()


class LogWriteError(DriveILError):
    pass


class _NamedFile:
    """A file whose failed writes name it: a disk that fills up mid-log is one line with the log's path."""

    def __init__(self, file, path: Path) -> None:
        self._file, self._path = file, path

    def _named(self, call, *args):
        try:
            return call(*args)
        except OSError as exc:
            exc.filename = exc.filename or str(self._path)
            raise

    def write(self, data) -> int:
        return self._named(self._file.write, data)

    def flush(self) -> None:
        self._named(self._file.flush)

    def __getattr__(self, name: str):
        return getattr(self._file, name)


class LogWriter:
    """An MCAP log of one run; use as a context manager, one episode at a time."""

    def __init__(
        self,
        path: str | Path,
        *,
        scenario: Scenario,
        sensor_spec: FeatureSpec,
        backend_version: str,
        command: str | None = None,
        scene: bool = True,
    ) -> None:
        self.path = Path(path)
        self._partial = files.partial_path(self.path)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = _NamedFile(open(self._partial, "wb"), self.path)  # noqa: SIM115  (closed in close())
        except OSError as exc:
            raise LogWriteError(f"{self.path}: cannot write: {exc.strerror}") from None
        self._mcap = McapWriter(self._file, compression=CompressionType.ZSTD)
        self._mcap.start(profile=PROFILE, library=f"drive-il {__version__}")
        self._channels: dict[str, int] = {}
        self._spec = sensor_spec
        self._scenario_hash = scenario.world_hash()
        # a scene entity outlives its step by half a decision, so Foxglove drops what is not redrawn
        self._scene_lifetime_ns = round(1.5e9 / scenario.timing.decision_hz)
        self._scene = scene
        self._episode = -1
        self._next_start_ns = 0
        self._start_ns = 0
        self._steps: list[StepLog] = []
        self._info: EpisodeInfo | None = None
        self._mcap.add_metadata(
            METADATA_NAME,
            {
                "schema_version": str(SCHEMA_VERSION),
                "drive_il_version": __version__,
                "scenario_name": scenario.name,
                "scenario_hash": scenario.content_hash(),
                "world_hash": scenario.world_hash(),
                "scenario_config": json.dumps(scenario.model_dump(mode="json"), sort_keys=True),
                "backend": scenario.backend.value,
                "backend_version": backend_version,
                "action_space": scenario.action.space.value,
                "sensor_spec": json.dumps(sensor_spec.to_json(), sort_keys=True),
                "command": command if command is not None else " ".join(sys.argv),
                # A SUMO log carries its input files: a replay never reads the paths it names.
                **({sumo_inputs.METADATA_KEY: sumo_inputs.embedded(scenario.sumo)} if scenario.sumo else {}),
            },
        )

    @property
    def last_episode_steps(self) -> list[StepLog]:
        """The steps of the episode written last (kept until the next one starts)."""
        return list(self._steps)

    # ------------------------------------------------------------------ episodes

    def start_episode(self, info: EpisodeInfo, world: World) -> int:
        if self._info is not None:
            raise RuntimeError("start_episode() while an episode is open")
        self._episode += 1
        self._info = info
        self._steps = []
        self._start_ns = self._next_start_ns
        self._write(
            Topic.EPISODE_START,
            message_class("EpisodeStart")(
                episode=self._episode,
                seed=info.seed,
                policy=info.policy,
                round=info.round,
                ego_driver=info.ego_driver.value,
                labeler=info.labeler,
                beta=info.beta,
                scenario_hash=self._scenario_hash,
            ),
            self._start_ns,
        )
        self._write(Topic.ROAD, codec.road_message(world.lanes, episode=self._episode), self._start_ns)
        return self._episode

    def step(self, log: StepLog) -> None:
        if self._info is None:
            raise RuntimeError("step() outside an episode")
        e, k = self._episode, log.world.step
        t = self._time_ns(log.world)
        self._write(Topic.WORLD, codec.world_message(log.world, episode=e), t)
        obs = np.ascontiguousarray(log.observation, dtype="<f4")
        self._write(
            Topic.OBSERVATION,
            message_class("Observation")(
                episode=e,
                step=k,
                data=obs.tobytes(),
                shape=list(obs.shape),
                spec_fingerprint=self._spec.fingerprint(),
            ),
            t,
        )
        if log.label is not None:
            self._write(Topic.EXPERT_LABEL, codec.action_message(log.label, episode=e, step=k), t)
        self._write(Topic.EXECUTED_ACTION, codec.action_message(log.executed, episode=e, step=k), t)
        self._write(
            Topic.CONTROL,
            message_class("Control")(
                episode=e,
                step=k,
                driver=log.driver.value,
                reason=log.reason,
                beta=self._info.beta,
                round=self._info.round,
                query=log.query,
            ),
            t,
        )
        if log.plan is not None:
            self._write(Topic.EXPERT_PLAN, codec.plan_message(log.plan, episode=e, step=k), t)
        self._write(Topic.REWARD, message_class("Reward")(episode=e, step=k, reward=log.reward), t)
        if log.cost_to_go is not None:
            self._write(
                Topic.COST_TO_GO,
                message_class("CostToGo")(
                    episode=e,
                    step=k,
                    actions=[a.name for a in MetaAction][: len(log.cost_to_go)],
                    cost=[float(c) for c in log.cost_to_go],
                    rollout_steps=log.rollout_steps,
                ),
                t,
            )
        if self._scene:
            self._write_scene(
                log.world, t, expert=log.driver is not Driver.STUDENT, plan=log.plan, lanes=k == 0
            )
        for j, world in enumerate(log.substeps, start=1):  # after the step's messages: log times increase
            message = codec.world_message(world, episode=e, physics_step=j)
            self._write(Topic.SUBSTEP_WORLD, message, self._time_ns(world))
        self._steps.append(log)

    def end_episode(self, final_world: World, record: EpisodeRecord) -> None:
        """Close the episode: terminal world, its end and training samples, then make it durable."""
        if self._info is None:
            raise RuntimeError("end_episode() outside an episode")
        e = self._episode
        t = self._time_ns(final_world)
        self._write(Topic.WORLD, codec.world_message(final_world, episode=e), t)
        if self._scene:
            self._write_scene(final_world, t, expert=False, plan=None, lanes=False)
        expert_steps = sum(s.driver is Driver.EXPERT for s in self._steps)
        takeovers = sum(
            1
            for a, b in zip([None, *self._steps[:-1]], self._steps, strict=True)
            if b.driver is Driver.EXPERT and (a is None or a.driver is not Driver.EXPERT) and b.reason
        )
        self._write(
            Topic.EPISODE_END,
            message_class("EpisodeEnd")(
                episode=e,
                steps=record.steps,
                outcome=record.outcome.value,
                error=record.error,
                collided=record.collided,
                offroad=bool(record.offroad.any()),
                mean_speed_mps=float(record.speed_mps.mean()),
                progress_m=episode_progress_m(record),
                episode_return=float(record.reward.sum()),
                min_ttc_s=float(record.ttc_s.min()),
                takeovers=takeovers,
                expert_steps=expert_steps,
            ),
            t,
        )
        # The samples get a chunk of their own, so a data loader reads only those chunks.
        self._mcap.flush()
        self._write(Topic.EPISODE_SAMPLES, self._samples(), t)
        self._mcap.flush()  # close the chunk: the episode no longer depends on what comes next
        self._file.flush()
        os.fsync(self._file.fileno())
        self._next_start_ns = t + EPISODE_GAP_NS
        self._info = None

    def close(self, *, complete: bool = True) -> None:
        """Finish the MCAP file; when ``complete``, rename it from its hidden partial name to :attr:`path`.

        Until then the log lives at ``.NAME.partial``: episode by episode durable (each one is fsynced
        as it ends, so ``drive-il logs recover`` can save them after a kill) but never read as a log.
        """
        if self._file.closed:
            return
        try:
            self._mcap.finish()
            self._file.flush()
            os.fsync(self._file.fileno())
            self._file.close()
            if complete:
                os.replace(self._partial, self.path)
                files.fsync_folder(self.path.parent)
        except OSError as exc:
            raise LogWriteError(f"{self.path}: cannot write: {exc.strerror}") from None

    def __enter__(self) -> LogWriter:
        return self

    def __exit__(self, exc_type, *exc: object) -> None:
        self.close(complete=exc_type is None)

    # ------------------------------------------------------------------ helpers

    def _samples(self):
        steps = self._steps
        n = len(steps)
        obs = (
            np.stack([s.observation for s in steps]).astype("<f4")
            if n
            else np.zeros((0, *self._spec.shape), "<f4")
        )
        meta_label = np.array([_meta(s.label) for s in steps], "i1")
        cont_label = np.array([_cont(s.label) for s in steps], "<f4").reshape(n, 2)
        meta_exec = np.array([_meta(s.executed) for s in steps], "i1")
        cont_exec = np.array([_cont(s.executed) for s in steps], "<f4").reshape(n, 2)
        expert = np.array([s.driver is Driver.EXPERT for s in steps], "u1")
        weight = np.array([s.weight for s in steps], "<f4")
        collides = np.array([_collides(s.plan) for s in steps], "i1").reshape(n, COLLIDES_COLUMNS)
        estimated = [s.cost_to_go for s in steps if s.cost_to_go is not None]
        cost_to_go = b""
        if estimated:
            nan = np.full(len(estimated[0]), np.nan)
            cost_to_go = np.array(
                [nan if s.cost_to_go is None else s.cost_to_go for s in steps], "<f4"
            ).tobytes()
        return message_class("EpisodeSamples")(
            episode=self._episode,
            steps=n,
            seed=self._info.seed,
            policy=self._info.policy,
            round=self._info.round,
            observation_shape=list(self._spec.shape),
            observations=obs.tobytes(),
            label_meta=meta_label.tobytes(),
            label_continuous=cont_label.tobytes(),
            executed_meta=meta_exec.tobytes(),
            executed_continuous=cont_exec.tobytes(),
            expert_drove=expert.tobytes(),
            weight=weight.tobytes(),
            cost_to_go=cost_to_go,
            label_collides=collides.tobytes(),
        )

    def _time_ns(self, world: World) -> int:
        return self._start_ns + round(world.time_s * 1e9)

    def _write_scene(self, world: World, t: int, *, expert: bool, plan: Plan | None, lanes: bool) -> None:
        path = plan.path_m if plan is not None else None
        self._write(
            Topic.SCENE,
            scene_update(
                world,
                log_time_ns=t,
                expert_drives=expert,
                plan_path_m=path,
                lanes_now=lanes,
                lifetime_ns=self._scene_lifetime_ns,
            ),
            t,
        )
        self._write(Topic.EGO_FRAME, ego_transform(world, log_time_ns=t), t)

    def _write(self, topic: str, message, log_time_ns: int) -> None:
        channel = self._channels.get(topic)
        if channel is None:
            schema = register_schema(self._mcap, type(message))
            channel = self._mcap.register_channel(
                topic=topic, message_encoding=MessageEncoding.Protobuf, schema_id=schema
            )
            self._channels[topic] = channel
        self._mcap.add_message(
            channel_id=channel,
            log_time=log_time_ns,
            publish_time=log_time_ns,
            data=message.SerializeToString(),
        )


COLLIDES_COLUMNS = len(MetaAction)
"""Per-step ``label_collides`` columns: whether the labeler's best plan starting with each meta-action collides."""


def _collides(plan: Plan | None) -> list[int]:
    """1/0 per meta-action from the plan's ``action_collides``; -1 where nobody judged the actions."""
    if plan is None or len(plan.action_collides) != COLLIDES_COLUMNS:
        return [-1] * COLLIDES_COLUMNS
    return [int(c) for c in plan.action_collides]


def _meta(action: Action | None) -> int:
    return int(action) if isinstance(action, MetaAction) else -1


def _cont(action: Action | None) -> tuple[float, float]:
    if isinstance(action, ContinuousAction):
        return (action.acceleration_mps2, action.steering_rad)
    return (np.nan, np.nan)
