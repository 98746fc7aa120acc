"""Minari datasets from real logs: opened by ``minari.load_dataset``, step for step the logs' ``load_dataset``."""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np
import pytest

from drive_il.cli.main import main
from drive_il.envs.spaces import action_space, observation_space
from drive_il.recording.dataset import load_dataset
from drive_il.recording.minari_export import episode_endings, export_minari
from drive_il.recording.reader import episodes
from drive_il.scenarios import load_scenario
from drive_il.sensors import make_sensor

minari = pytest.importorskip("minari", reason="the ecosystem extra (pip install -e '.[ecosystem]')")


@pytest.fixture(scope="module")
def highway_log(tmp_path_factory, collect) -> Path:
    return collect(tmp_path_factory.mktemp("minari"), "highway", 2, 200005)


def _load(root: Path, dataset_id: str, monkeypatch):
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    return minari.load_dataset(dataset_id)


def test_a_minari_dataset_of_expert_logs_is_the_logs_dataset(highway_log: Path, tmp_path: Path, monkeypatch):
    n = export_minari([highway_log], tmp_path, "drive_il/highway-v0")
    dataset = _load(tmp_path, "drive_il/highway-v0", monkeypatch)
    data = load_dataset([highway_log], labelled_only=False)
    assert n == len(data) == dataset.total_steps and dataset.total_episodes == 2
    scenario = load_scenario("highway")
    assert dataset.observation_space == observation_space(make_sensor(scenario.sensor).spec)
    assert dataset.action_space == action_space(scenario.action)[0]
    ends = {e.start.seed: e.end for e in episodes(highway_log)}
    for k, episode in enumerate(dataset.iterate_episodes()):
        rows = data.episode == k
        assert np.array_equal(episode.observations[:-1], data.observations[rows])
        assert np.array_equal(episode.observations[-1], data.observations[rows][-1])
        assert np.array_equal(episode.actions, data.label_meta[rows])
        assert np.array_equal(episode.infos["executed_action"], data.executed_meta[rows])
        assert episode.infos["labelled"].all() and (episode.infos["seed"] == data.seed[rows]).all()
        end = ends[int(data.seed[rows][0])]
        assert episode.rewards.sum() == pytest.approx(end.episode_return, rel=1e-9)
        assert (
            episode.terminations[-1] == (end.outcome == "collision") and not episode.terminations[:-1].any()
        )
        assert episode.truncations[-1] == (end.outcome == "time_limit") and not episode.truncations[:-1].any()
        assert all(dataset.observation_space.contains(o) for o in episode.observations)
    env = dataset.recover_environment()  # a shipped scenario's log names its registered environment
    assert env.spec.id == "drive_il/highway" and env.observation_space == dataset.observation_space
    env.close()


def test_continuous_steering_labels_keep_the_environment_s_layout(tmp_path: Path, monkeypatch, collect):
    log = collect(tmp_path, "lane-keeping", 1, 200006)
    export_minari([log], tmp_path / "datasets", "lane-keeping-v0")
    episode = next(_load(tmp_path / "datasets", "lane-keeping-v0", monkeypatch).iterate_episodes())
    data = load_dataset([log])
    assert episode.actions.shape == (len(data), 1)  # steering only, as the environment's Box
    assert np.array_equal(episode.actions[:, 0], data.label_continuous[:, 1])
    assert len(episode.rewards) == len(episode_endings(log)[0].rewards) == len(data)


def test_the_command_writes_refuses_an_existing_id_and_replaces_it_with_force(highway_log, tmp_path, capsys):
    args = [
        "logs",
        "export",
        str(highway_log),
        "--format",
        "minari",
        "--out",
        str(tmp_path),
        "--dataset-id",
        "d-v0",
    ]
    assert main(args) == 0 and "steps (minari" in capsys.readouterr().out
    assert main(args) == 2 and "exists; --force replaces it" in capsys.readouterr().err
    assert main([*args, "--force"]) == 0


def test_without_minari_the_command_is_one_line_and_exit_2(highway_log, tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(
        sys.modules, "minari", None
    )  # an import of it now fails, as where it is not installed
    args = ["logs", "export", str(highway_log), "--format", "minari", "--out", str(tmp_path)]
    assert main(args) == 2
    assert capsys.readouterr().err.strip() == (
        "--format minari: Minari is not installed (pip install -e '.[ecosystem]')"
    )


def test_unlabelled_steps_carry_the_executed_action_and_say_so():
    """Pure logic on synthetic rows: where nobody labelled a step, the action is what ran."""
    from learning.conftest import random_labels

    from drive_il.recording.minari_export import step_actions

    spec = make_sensor(load_scenario("highway").sensor).spec
    data = random_labels(spec, np.random.default_rng(0), n=40)
    label = data.label_meta.copy()
    label[::3] = -1
    executed = np.random.default_rng(1).integers(0, 5, 40).astype(np.int8)
    data = dataclasses.replace(data, label_meta=label, executed_meta=executed)
    actions, executed_out, labelled = step_actions(data, slice(0, 2))
    assert np.array_equal(labelled, label >= 0) and np.array_equal(executed_out, executed)
    assert np.array_equal(actions, np.where(label >= 0, label, executed))
    steering = random_labels(spec, np.random.default_rng(2), n=10, continuous=True)
    cont = steering.label_continuous.copy()
    cont[0] = np.nan
    ran = np.random.default_rng(3).normal(size=(10, 2)).astype(np.float32)
    steering = dataclasses.replace(steering, label_continuous=cont, executed_continuous=ran)
    actions, _, labelled = step_actions(steering, slice(1, 2))
    assert actions.shape == (10, 1) and not labelled[0] and labelled[1:].all()
    assert actions[0, 0] == ran[0, 1] and np.array_equal(actions[1:, 0], cont[1:, 1])
