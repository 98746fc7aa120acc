"""Observing recorded worlds again: the rollout's own draw reproduces the log, another draw keeps every label."""

from __future__ import annotations

from dataclasses import fields

import numpy as np
import pytest

from drive_il.config import KinematicsSensorConfig
from drive_il.recording.dataset import Dataset, SensorDraw, load_dataset, recorded_worlds, stacked_draws
from drive_il.recording.reader import LogError, iter_messages
from drive_il.recording.writer import Topic
from drive_il.rollout.episode import sensor_rng
from drive_il.scenarios import load_scenario
from drive_il.sensors import make_sensor


@pytest.fixture(scope="module")
def log(tmp_path_factory, collect):
    return collect(tmp_path_factory.mktemp("draws"), "highway", 2, 7)


def _draw(d: int) -> SensorDraw:
    return SensorDraw(sensor=make_sensor(load_scenario("highway").sensor), draw=d)


def test_the_rollouts_own_sensor_draw_on_the_logged_worlds_is_the_logged_observation(log):
    worlds = recorded_worlds(log)
    sensor = make_sensor(load_scenario("highway").sensor)
    episodes = 0
    for _, _, m in iter_messages(log, [Topic.EPISODE_SAMPLES]):
        logged = np.frombuffer(m.observations, "<f4").reshape(m.steps, *sensor.spec.shape)
        sensor.reset(sensor_rng(m.seed))
        again = np.stack([sensor.observe(worlds[m.episode][k]) for k in range(m.steps)])
        np.testing.assert_array_equal(again, logged)
        episodes += 1
    assert episodes == 2


def test_another_draw_keeps_every_label_and_row_and_changes_only_what_the_sensor_saw(log):
    recorded, first, again, second = (
        load_dataset([log], sensor_draw=d) for d in (None, _draw(1), _draw(1), _draw(2))
    )
    for f in fields(Dataset):
        value = getattr(recorded, f.name)
        if isinstance(value, np.ndarray) and f.name not in ("observations", "history", "draw"):
            np.testing.assert_array_equal(getattr(first, f.name), value, err_msg=f.name)
    assert set(recorded.draw) == {0} and set(first.draw) == {1} and set(second.draw) == {2}
    np.testing.assert_array_equal(again.observations, first.observations)  # a draw is reproducible
    assert not np.array_equal(first.observations, recorded.observations)
    assert not np.array_equal(first.observations, second.observations)
    ego_lanes = (slice(None), 0, 0)  # the ego's lanes on its left: noise-free, the same in every draw
    np.testing.assert_array_equal(first.observations[ego_lanes], recorded.observations[ego_lanes])
    step1 = first.step > 0  # the history is the draw's own earlier observation, not the logged one
    np.testing.assert_array_equal(first.history[1:, 0][step1[1:]], first.observations[:-1][step1[1:]])


def test_stacked_draws_keep_the_episode_ids_so_a_split_keeps_every_draw_of_a_state_on_one_side(log):
    recorded = load_dataset([log])
    stacked = stacked_draws(recorded, [load_dataset([log], sensor_draw=_draw(d)) for d in (1, 2)])
    assert len(stacked) == 3 * len(recorded)
    assert sorted(np.unique(stacked.draw)) == [0, 1, 2]
    train, val = stacked.split_by_episode(0.5, np.random.default_rng(0))
    assert not set(train.episode) & set(val.episode)
    assert len(val) == 3 * np.isin(recorded.episode, val.episode).sum()


def test_stacked_draws_refuse_rows_that_are_not_the_recorded_ones(log):
    recorded = load_dataset([log])
    with pytest.raises(ValueError, match="not the recorded data's"):
        stacked_draws(recorded, [recorded.select(np.arange(len(recorded)) > 0)])


def test_a_draw_numbered_zero_and_a_sensor_of_another_spec_are_refused(log):
    with pytest.raises(ValueError, match=r"SensorDraw\.draw: expected at least 1"):
        _draw(0)
    other = SensorDraw(sensor=make_sensor(KinematicsSensorConfig(vehicles=3)), draw=1)
    with pytest.raises(LogError, match=r"recorded with another sensor than the draw's"):
        load_dataset([log], sensor_draw=other)
