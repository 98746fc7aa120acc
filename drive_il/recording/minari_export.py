"""Logs to a Minari 0.5 dataset: ``MINARI_DATASETS_PATH=OUT minari.load_dataset(ID)`` opens it.

One Minari episode per logged episode, every step of it (labelled or not: an episode is a trajectory,
not a bag of samples), with the environment's spaces (:mod:`drive_il.envs.spaces`):

- ``observations`` ``(T + 1, *shape)``: the student's sensor array at each decision, then once more the
  last one: a log holds the terminal *world* but no sensor reading of it (the sensor is not read after
  the last action), and Minari needs T + 1 rows;
- ``actions`` ``(T,)`` or ``(T, A)``: the expert's labels, what a learner imitates; at a step nobody
  labelled (the autopilot's logs), the executed action, with ``infos["labelled"]`` false;
- ``rewards``: the gymnasium environment's (:mod:`drive_il.envs`): the scenario's task cost negated, -1 for
  the step that collides (:func:`drive_il.learning.cost.step_rewards`), priced from the logged worlds; the
  simulator's own reward, as logged, is ``infos["sim_reward"]``; ``terminations`` true at the last step of an episode that ended
  in a collision or at the task's end, ``truncations`` true at the last step of one that ran out of time
  (or that the simulator refused);
- ``infos`` (T rows, row t about the action taken from observation t): ``executed_action``,
  ``expert_drove``, ``labelled``, ``sim_reward``, ``step``, and per episode (repeated) ``seed`` and ``round``.

Minari is imported here only; :func:`export_minari` is the one entry point.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np

from drive_il.config import ActionConfig
from drive_il.envs.spaces import action_space, observation_space
from drive_il.evaluation.records import TERMINAL_OUTCOMES, Outcome
from drive_il.learning.cost import step_rewards
from drive_il.recording import codec
from drive_il.recording.dataset import Dataset, load_dataset
from drive_il.recording.export import ExportError
from drive_il.recording.reader import LogMetadata, iter_messages, read_metadata
from drive_il.recording.replay import scenario_of
from drive_il.recording.writer import Topic
from drive_il.rollout.episode import EgoTrace
from drive_il.scenarios import load_scenario, shipped_scenarios


@dataclass(frozen=True, eq=False)
class EpisodeEnding:
    """What a log says of an episode besides its samples, ``(T,)`` each: the environment's rewards (the task
    cost negated), the simulator's logged rewards, and the episode's outcome."""

    rewards: np.ndarray
    sim_rewards: np.ndarray
    outcome: str

    @property
    def terminated(self) -> bool:
        return Outcome(self.outcome) in TERMINAL_OUTCOMES


def episode_endings(path: Path) -> list[EpisodeEnding]:
    """The rewards and outcome of each episode of ``path`` with at least one step, in file order.

    The order is :func:`load_dataset`'s episode numbering of the same file.
    """
    scenario = scenario_of(path)
    rewards: dict[int, dict[int, float]] = {}
    lanes: dict[int, tuple] = {}
    traces: dict[int, EgoTrace] = {}
    endings: list[EpisodeEnding] = []
    for topic, _, message in iter_messages(path, [Topic.ROAD, Topic.WORLD, Topic.REWARD, Topic.EPISODE_END]):
        e = message.episode
        if topic == Topic.ROAD:
            lanes[e] = codec.lanes_from_message(message)
        elif topic == Topic.WORLD:
            traces.setdefault(e, EgoTrace.start()).add(codec.world_from_message(message, lanes.get(e, ())))
        elif topic == Topic.REWARD:
            rewards.setdefault(e, {})[message.step] = message.reward
        elif message.steps > 0:
            by_step = rewards.pop(e, {})
            sim = np.array([by_step.get(k, np.nan) for k in range(message.steps)], np.float64)
            trace = traces.pop(e)
            if len(trace.time_s) != message.steps + 1:
                raise ExportError(
                    f"{path}: episode {e} has {len(trace.time_s)} worlds for {message.steps} steps"
                )
            collided = message.outcome == Outcome.COLLISION.value
            task = step_rewards(trace, scenario, collided=collided)
            endings.append(EpisodeEnding(rewards=task, sim_rewards=sim, outcome=message.outcome))
    return endings


def step_actions(data: Dataset, kept: slice) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(actions, executed, labelled)`` of ``data``'s rows in the action space's layout."""
    if data.action_space == "discrete_meta":
        labelled = data.label_meta >= 0
        executed = data.executed_meta.astype(np.int64)
        return np.where(labelled, data.label_meta, executed).astype(np.int64), executed, labelled
    labelled = np.isfinite(data.label_continuous[:, 0])
    executed = data.executed_continuous[:, kept]
    return np.where(labelled[:, None], data.label_continuous[:, kept], executed), executed, labelled


def episode_buffers(path: Path, kept: slice, first_id: int) -> list:
    """Minari ``EpisodeBuffer`` s of every episode in ``path``, numbered from ``first_id``."""
    from minari.data_collector.episode_buffer import EpisodeBuffer

    data = load_dataset([path], labelled_only=False)
    endings = episode_endings(path)
    if len(endings) != len(data.episodes):
        raise ExportError(f"{path}: {len(data.episodes)} episodes of samples but {len(endings)} episode ends")
    actions, executed, labelled = step_actions(data, kept)
    buffers = []
    for k, ending in enumerate(endings):
        rows = np.flatnonzero(data.episode == k)
        rows = rows[np.argsort(data.step[rows], kind="stable")]
        if len(rows) != len(ending.rewards):
            raise ExportError(
                f"{path}: episode {k} has {len(rows)} samples but {len(ending.rewards)} rewards"
            )
        if np.isnan(ending.sim_rewards).any():
            missing = int(np.flatnonzero(np.isnan(ending.sim_rewards))[0])
            raise ExportError(f"{path}: episode {k} has no /drive_il/reward message for step {missing}")
        last = np.arange(len(rows)) == len(rows) - 1
        buffers.append(
            EpisodeBuffer(
                id=first_id + k,
                seed=int(data.seed[rows[0]]),
                observations=np.concatenate([data.observations[rows], data.observations[rows[-1:]]]),
                actions=actions[rows],
                rewards=ending.rewards,
                terminations=last & ending.terminated,
                truncations=last & (not ending.terminated),
                infos={
                    "executed_action": executed[rows],
                    "expert_drove": data.expert_drove[rows],
                    "labelled": labelled[rows],
                    "sim_reward": ending.sim_rewards,
                    "step": data.step[rows].astype(np.int64),
                    "seed": data.seed[rows],
                    "round": data.round[rows].astype(np.int64),
                },
            )
        )
    return buffers


@contextlib.contextmanager
def shipped_env(meta: LogMetadata) -> Iterator[gym.Env | None]:
    """The registered environment of the log's scenario when it is a shipped scenario, unchanged (same
    content hash), so that ``dataset.recover_environment()`` makes it; None for any other scenario."""
    import drive_il.envs  # noqa: F401  (registers drive_il/<scenario>)

    path = shipped_scenarios().get(meta.scenario_name)
    if path is None or load_scenario(path).content_hash() != meta.scenario_hash:
        yield None
        return
    env = gym.make(f"drive_il/{meta.scenario_name}")
    try:
        yield env
    finally:
        env.close()


@contextlib.contextmanager
def _datasets_root(out: Path) -> Iterator[None]:
    """``MINARI_DATASETS_PATH`` set to ``out`` (Minari finds its root only there), restored afterwards.

    Minari's advice to give an author, a code link and an evaluation environment is silenced: a dataset
    made from logs has none of them to give.
    """
    previous = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(out)
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", category=UserWarning, module="minari")
            yield
    finally:
        if previous is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = previous


def export_minari(logs: list[Path], out: Path, dataset_id: str, *, force: bool = False) -> int:
    """Write the Minari dataset ``dataset_id`` under the folder ``out``; the number of steps written.

    ``out`` plays ``MINARI_DATASETS_PATH``; the dataset lands in ``out/<dataset_id>/``, which must not
    exist yet (Minari never overwrites a dataset) unless ``force`` (then it is deleted first). Minari
    writes in place: a failed export can leave a partial dataset behind, which ``force`` replaces.
    """
    try:
        import minari
    except ImportError:
        raise ExportError(
            "--format minari: Minari is not installed (pip install -e '.[ecosystem]')"
        ) from None
    meta = read_metadata(logs[0])
    obs_space = observation_space(meta.sensor_spec)
    act_space, kept = action_space(ActionConfig.model_validate(meta.scenario_config["action"]))
    buffers = []
    for path in logs:
        theirs = read_metadata(path)
        if theirs.sensor_spec != meta.sensor_spec or theirs.action_space != meta.action_space:
            raise ExportError(
                f"{path}: sensor or action space differs from {logs[0]}'s; one dataset, one env"
            )
        buffers += episode_buffers(path, kept, len(buffers))
    if not buffers:
        raise ExportError(f"{logs[0]}: no episode with a step to export")
    target = out / dataset_id
    if target.exists() and not force:
        raise ExportError(f"{target}: a Minari dataset of that id exists; --force replaces it")
    if target.exists():
        shutil.rmtree(target)
    try:
        with _datasets_root(out), shipped_env(meta) as env:
            minari.create_dataset_from_buffers(
                dataset_id=dataset_id,
                buffer=buffers,
                env=env,
                observation_space=obs_space,
                action_space=act_space,
                algorithm_name=f"drive-il {meta.scenario_name}: the privileged expert's labels",
                description=f"drive-il logs of scenario {meta.scenario_name} (world hash "
                f"{meta.world_hash[:12]}): actions are the expert's labels, infos hold the executed actions",
                jpeg_encoding=False,
            )
    except ValueError as exc:  # Minari's own refusals (a malformed id): one line
        raise ExportError(f"--format minari: {exc}") from None
    return sum(len(b.rewards) for b in buffers)
