"""Logs to training arrays: the one path from driving to learning.

:func:`load_dataset` reads only each episode's ``EpisodeSamples`` message (which repeats
the episode's policy, seed and round for filtering), streaming one chunk at a time, so a
data set of many files never holds more than the arrays it returns. Splits are
by episode, never by step: consecutive steps are nearly identical, and a
step-wise split would leak the validation set into training.
"""

from __future__ import annotations

import hashlib
from collections.abc import Collection, Iterable, Sequence
from dataclasses import dataclass, fields, replace
from pathlib import Path

import numpy as np

from drive_il.recording import codec
from drive_il.recording.reader import LogError, iter_messages, read_metadata
from drive_il.recording.writer import COLLIDES_COLUMNS, Topic
from drive_il.sensors.base import Sensor
from drive_il.sensors.spec import FeatureSpec
from drive_il.sim.world import World

COST_COLUMNS = 5
"""Cost-to-go columns: one per meta-action."""
HISTORY_FRAMES = 2
"""Earlier observations a data set keeps per step: the longest memory a student's feature map reads."""
RESENSE_STREAM = 7
"""Index of a sensor draw's RNG stream in the episode seed's SeedSequence (the rollouts' sensor uses 1)."""


@dataclass(frozen=True, eq=False)
class SensorDraw:
    """Observe every recorded world again, with the student's sensor and a fresh draw of its noise.

    The expert labels the world, not the observation: its action and its collision flags depend on the
    privileged state alone, while the student sees one noisy, lossy draw of it. Another draw of the sensor
    on the same recorded worlds is another sample of the same state's observation, with the same labels,
    and costs no expert time. ``draw`` (at least 1) numbers the draw: draw d of an episode seeds the sensor
    from ``(seed, RESENSE_STREAM, d)``, so it differs from the rollout's own draw and from every other.

    Attributes:
        sensor: a fresh sensor of the recording's kind (its spec must be the logs').
        draw: the draw's number, at least 1.
    """

    sensor: Sensor
    draw: int

    def __post_init__(self) -> None:
        if self.draw < 1:
            raise ValueError(
                f"SensorDraw.draw: expected at least 1 (0 is the recorded draw), got {self.draw}"
            )

    def observe(self, worlds: Sequence[World], seed: int) -> np.ndarray:
        """``(T, *spec.shape)`` float32: the sensor's observations of one episode's worlds, steps 0..T-1."""
        self.sensor.reset(
            np.random.default_rng(np.random.SeedSequence([int(seed), RESENSE_STREAM, self.draw]))
        )
        return np.stack([self.sensor.observe(w) for w in worlds]).astype(np.float32, copy=False)


def recorded_worlds(path: Path) -> dict[int, dict[int, World]]:
    """Every decision step's world in the log, by the file's episode number and the step."""
    lanes: dict[int, tuple] = {}
    worlds: dict[int, dict[int, World]] = {}
    for topic, _, message in iter_messages(path, [Topic.ROAD, Topic.WORLD]):
        if topic == Topic.ROAD:
            lanes[message.episode] = codec.lanes_from_message(message)
        else:
            world = codec.world_from_message(message, lanes[message.episode])
            worlds.setdefault(message.episode, {})[world.step] = world
    return worlds


def history_of(observations: np.ndarray, frames: int = HISTORY_FRAMES) -> np.ndarray:
    """``(T, frames, *shape)`` one episode's earlier observations per step, most recent first; before the
    episode's first step, its first observation."""
    t = np.arange(len(observations))
    return np.stack([observations[np.maximum(t - m, 0)] for m in range(1, frames + 1)], axis=1)


@dataclass(frozen=True, eq=False)
class Dataset:
    """N labelled steps from one or more logs.

    Attributes:
        observations: ``(N, *spec.shape)`` float32, the student's sensor output.
        label_meta: ``(N,)`` int8, the expert's meta-action (-1 where not discrete or unlabelled).
        label_continuous: ``(N, 2)`` float32, the expert's (acceleration [m/s^2], steering [rad]), NaN if none.
        executed_meta, executed_continuous: what actually ran, same layout.
        expert_drove: ``(N,)`` bool, the expert produced the executed action.
        weight: ``(N,)`` float32 training weights.
        episode: ``(N,)`` int64, episode id unique across the loaded files.
        step: ``(N,)`` int32, step within the episode.
        round: ``(N,)`` int32, DAgger round the episode was collected in.
        seed: ``(N,)`` int64, the episode's seed.
        spec: the sensor's feature spec (identical for every file).
        action_space: ``discrete_meta`` or ``continuous``.
        sources: ``(path, sha256)`` of every file read.
        cost_to_go: ``(N, 5)`` float32, AggreVaTe's estimated cost of each meta-action, NaN where
            not estimated (filled with NaN when not given).
        label_collides: ``(N, 5)`` int8, per meta-action 1 when the expert's best plan starting with it
            is predicted to collide, 0 when not, -1 where unknown (no plan, or logs older than the field).
        history: ``(N, HISTORY_FRAMES, *spec.shape)`` float32, the observations one, two, ...
            decisions earlier in the same episode, most recent first (the episode's first observation
            where the episode is younger, and the step's own when not given): what a student with a
            memory also saw. Taken before any filtering, so a takeover segment's first step still has
            the student's last observations before it.
        draw: ``(N,)`` int16, which draw of the sensor a row's observation and history are: 0 the logged
            one, d >= 1 :class:`SensorDraw` d of the same recorded world (zeros when not given).
    """

    observations: np.ndarray
    label_meta: np.ndarray
    label_continuous: np.ndarray
    executed_meta: np.ndarray
    executed_continuous: np.ndarray
    expert_drove: np.ndarray
    weight: np.ndarray
    episode: np.ndarray
    step: np.ndarray
    round: np.ndarray
    seed: np.ndarray
    spec: FeatureSpec
    action_space: str
    sources: tuple[tuple[str, str], ...]
    cost_to_go: np.ndarray | None = None
    history: np.ndarray | None = None
    label_collides: np.ndarray | None = None
    draw: np.ndarray | None = None

    def __post_init__(self) -> None:
        n = self.observations.shape[0]
        if self.draw is None:
            object.__setattr__(self, "draw", np.zeros(n, np.int16))
        if self.label_collides is None:
            object.__setattr__(self, "label_collides", np.full((n, COLLIDES_COLUMNS), -1, np.int8))
        if self.cost_to_go is None:
            object.__setattr__(self, "cost_to_go", np.full((n, COST_COLUMNS), np.nan, np.float32))
        if self.history is None:
            repeated = np.repeat(self.observations[:, None], HISTORY_FRAMES, axis=1)
            object.__setattr__(self, "history", repeated)
        if self.history.shape != (n, HISTORY_FRAMES, *self.observations.shape[1:]):
            raise ValueError(
                f"history has shape {self.history.shape}, expected {(n, HISTORY_FRAMES, *self.observations.shape[1:])}"
            )
        if self.observations.shape[1:] != tuple(self.spec.shape):
            raise ValueError(
                f"observations have shape {self.observations.shape[1:]}, spec says {self.spec.shape}"
            )
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, np.ndarray) and value.shape[0] != n:
                raise ValueError(f"Dataset.{f.name}: {value.shape[0]} rows, expected {n}")

    @property
    def previous_observations(self) -> np.ndarray:
        """``(N, *spec.shape)`` the observation one decision earlier: ``history[:, 0]``."""
        return self.history[:, 0]

    def __len__(self) -> int:
        return int(self.observations.shape[0])

    @property
    def episodes(self) -> np.ndarray:
        return np.unique(self.episode)

    @classmethod
    def concatenate(cls, parts: Sequence[Dataset]) -> Dataset:
        """One data set from several with the same spec; episode ids are renumbered to stay unique."""
        if not parts:
            raise ValueError("nothing to concatenate")
        for p in parts[1:]:
            if p.spec != parts[0].spec or p.action_space != parts[0].action_space:
                raise LogError(
                    p.sources[0][0] if p.sources else "<data>", "sensor spec or action space differs"
                )
        offset, episode_ids = 0, []
        for p in parts:
            episode_ids.append(p.episode + offset)
            offset += int(p.episode.max()) + 1 if len(p) else 0
        arrays = {
            f.name: np.concatenate([getattr(p, f.name) for p in parts])
            for f in fields(cls)
            if isinstance(getattr(parts[0], f.name), np.ndarray) and f.name != "episode"
        }
        return cls(
            **arrays,
            episode=np.concatenate(episode_ids),
            spec=parts[0].spec,
            action_space=parts[0].action_space,
            sources=tuple(s for p in parts for s in p.sources),
        )

    def select(self, mask: np.ndarray) -> Dataset:
        return replace(
            self,
            **{
                f.name: getattr(self, f.name)[mask]
                for f in fields(self)
                if isinstance(getattr(self, f.name), np.ndarray)
            },
        )

    def split_by_episode(
        self, validation_fraction: float, rng: np.random.Generator
    ) -> tuple[Dataset, Dataset]:
        """(train, validation), whole episodes on each side; at least one episode for training."""
        ids = rng.permutation(self.episodes)
        n_val = round(validation_fraction * len(ids))
        if validation_fraction > 0 and len(ids) >= 2:
            n_val = max(n_val, 1)  # a validation set of zero episodes would silently be the training set
        n_val = min(n_val, len(ids) - 1)
        val = np.isin(self.episode, ids[:n_val])
        return self.select(~val), self.select(val)


def stacked_draws(recorded: Dataset, draws: Sequence[Dataset]) -> Dataset:
    """``recorded``'s rows, then each of ``draws``' (the same rows seen through other sensor draws,
    :class:`SensorDraw`). Episode ids are kept, not renumbered: a split by episode then keeps every draw of
    a state on the same side, so the held-out loss is not measured on another draw of a training state."""
    for d in draws:
        if not (np.array_equal(d.episode, recorded.episode) and np.array_equal(d.step, recorded.step)
                and np.array_equal(d.label_meta, recorded.label_meta)):  # fmt: skip
            raise ValueError("stacked_draws: a draw's rows are not the recorded data's")
    parts = [recorded, *draws]
    arrays = {
        f.name: np.concatenate([getattr(p, f.name) for p in parts])
        for f in fields(Dataset)
        if isinstance(getattr(recorded, f.name), np.ndarray)
    }
    return Dataset(**arrays, spec=recorded.spec, action_space=recorded.action_space, sources=recorded.sources)


def file_sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def load_dataset(
    paths: Sequence[str | Path],
    *,
    world_hash: str | None = None,
    policies: Iterable[str] | None = None,
    rounds: Iterable[int] | None = None,
    expert_drove: bool | None = None,
    labelled_only: bool = True,
    episodes: range | None = None,
    seeds: Collection[int] | None = None,
    sensor_draw: SensorDraw | None = None,
) -> Dataset:
    """Load and filter training samples from logs.

    Filters: ``world_hash`` (a file recorded in another world is an error, not skipped:
    mixing worlds silently is how experiments go wrong), ``policies`` and ``rounds``
    (per episode), ``expert_drove`` (per step; True keeps the expert's takeover segments,
    HG-DAgger style), ``labelled_only`` (drop steps without an expert label), ``episodes``
    (the file's own episode numbers to keep), ``seeds`` (the episode seeds to keep: the first N
    demonstrations of a collection split over several files). With ``sensor_draw``, the observations (and
    their history) are not the logged ones but that draw of the sensor on the logged worlds; every label,
    weight and filter is the same, row for row.
    """
    if not paths:
        raise LogError("<logs>", "no log files given")
    policies = set(policies) if policies is not None else None
    rounds = set(rounds) if rounds is not None else None
    spec: FeatureSpec | None = None
    space, first = "", ""
    parts: dict[str, list[np.ndarray]] = {
        name: [] for name in (*_COLUMNS, "episode", "step", "round", "seed")
    }
    sources = []
    next_episode = 0
    for raw in paths:
        path = Path(raw)
        meta = read_metadata(path)
        if spec is None:
            spec, space, first = meta.sensor_spec, meta.action_space, str(path)
        elif meta.sensor_spec != spec:
            raise LogError(
                path,
                f"sensor spec differs from {first}'s ({meta.sensor_spec.sensor} {dict(meta.sensor_spec.params)} vs "
                f"{spec.sensor} {dict(spec.params)}); logs of different sensors cannot be mixed",
            )
        elif meta.action_space != space:
            raise LogError(path, f"action space {meta.action_space} differs from {first}'s ({space})")
        if world_hash is not None and meta.world_hash != world_hash:
            raise LogError(
                path,
                f"recorded in another world (world hash {meta.world_hash[:12]}, expected {world_hash[:12]})",
            )
        if sensor_draw is not None and sensor_draw.sensor.spec != spec:
            raise LogError(
                path, f"recorded with another sensor than the draw's ({sensor_draw.sensor.spec.sensor})"
            )
        worlds = recorded_worlds(path) if sensor_draw is not None else {}
        for _, _, message in iter_messages(path, [Topic.EPISODE_SAMPLES]):
            if message.steps == 0 or (episodes is not None and message.episode not in episodes):
                continue
            if seeds is not None and message.seed not in seeds:
                continue
            if (policies is not None and message.policy not in policies) or (
                rounds is not None and message.round not in rounds
            ):
                continue
            columns = _decode_samples(message, spec)
            if sensor_draw is not None:
                episode_worlds = worlds.get(message.episode, {})
                if any(k not in episode_worlds for k in range(message.steps)):
                    raise LogError(path, f"episode {message.episode}: a step's world is missing")
                observations = sensor_draw.observe(
                    [episode_worlds[k] for k in range(message.steps)], message.seed
                )
                columns |= {"observations": observations, "history": history_of(observations)}
            columns["draw"] = np.full(
                message.steps, sensor_draw.draw if sensor_draw is not None else 0, np.int16
            )
            keep = np.ones(message.steps, bool)
            if expert_drove is not None:
                keep &= columns["expert_drove"] == expert_drove
            if labelled_only:
                keep &= (columns["label_meta"] >= 0) | np.isfinite(columns["label_continuous"][:, 0])
            for name in _COLUMNS:
                parts[name].append(columns[name][keep])
            parts["episode"].append(np.full(int(keep.sum()), next_episode, np.int64))
            parts["step"].append(np.arange(message.steps, dtype=np.int32)[keep])
            parts["round"].append(np.full(int(keep.sum()), message.round, np.int32))
            parts["seed"].append(np.full(int(keep.sum()), message.seed, np.int64))
            next_episode += 1
        sources.append((str(path), file_sha256(path)))
    assert spec is not None
    empty = {
        "observations": np.zeros((0, *spec.shape), np.float32),
        "label_meta": np.zeros(0, np.int8),
        "label_continuous": np.zeros((0, 2), np.float32),
        "executed_meta": np.zeros(0, np.int8),
        "executed_continuous": np.zeros((0, 2), np.float32),
        "expert_drove": np.zeros(0, bool),
        "weight": np.zeros(0, np.float32),
        "cost_to_go": np.zeros((0, COST_COLUMNS), np.float32),
        "history": np.zeros((0, HISTORY_FRAMES, *spec.shape), np.float32),
        "label_collides": np.zeros((0, COLLIDES_COLUMNS), np.int8),
        "draw": np.zeros(0, np.int16),
        "episode": np.zeros(0, np.int64),
        "step": np.zeros(0, np.int32),
        "round": np.zeros(0, np.int32),
        "seed": np.zeros(0, np.int64),
    }
    arrays = {name: np.concatenate(chunks) if chunks else empty[name] for name, chunks in parts.items()}
    return Dataset(**arrays, spec=spec, action_space=space, sources=tuple(sources))


_COLUMNS = (
    "observations",
    "label_meta",
    "label_continuous",
    "executed_meta",
    "executed_continuous",
    "expert_drove",
    "weight",
    "cost_to_go",
    "history",
    "label_collides",
    "draw",
)


def _decode_samples(message, spec: FeatureSpec) -> dict[str, np.ndarray]:
    n = message.steps
    observations = np.frombuffer(message.observations, "<f4").reshape(n, *spec.shape)
    return {
        "observations": observations,
        "history": history_of(observations),
        "label_collides": (
            np.frombuffer(message.label_collides, "i1").reshape(n, COLLIDES_COLUMNS)
            if message.label_collides
            else np.full((n, COLLIDES_COLUMNS), -1, np.int8)
        ),
        "label_meta": np.frombuffer(message.label_meta, "i1"),
        "label_continuous": np.frombuffer(message.label_continuous, "<f4").reshape(n, 2),
        "executed_meta": np.frombuffer(message.executed_meta, "i1"),
        "executed_continuous": np.frombuffer(message.executed_continuous, "<f4").reshape(n, 2),
        "expert_drove": np.frombuffer(message.expert_drove, "u1").astype(bool),
        "weight": np.frombuffer(message.weight, "<f4"),
        "cost_to_go": (
            np.frombuffer(message.cost_to_go, "<f4").reshape(n, COST_COLUMNS)
            if message.cost_to_go
            else np.full((n, COST_COLUMNS), np.nan, np.float32)
        ),
    }
