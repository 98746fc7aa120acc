"""Logs with every physics step's world (``/drive_il/substep_world``) and the animations drawn from them.

Real highway-env and libsumo episodes recorded to real MCAP files, each with and without sub-steps:
the decision worlds must not change, the sub-step worlds are as many as the physics steps, the log
passes ``logs check`` and replays, and the animation has one frame per physics step.
"""

from __future__ import annotations

import dataclasses
import io

import numpy as np
import pytest
from PIL import Image

from drive_il.policies.registry import policy_factory
from drive_il.recording import codec
from drive_il.recording.animation import Track, by_decision, poses, read_track
from drive_il.recording.camera import camera_for, frame_centres
from drive_il.recording.clip_files import episode_gif
from drive_il.recording.doctor import check_log
from drive_il.recording.reader import info
from drive_il.recording.replay import replay, substep_divergence
from drive_il.recording.writer import Topic
from drive_il.rollout.collection import record_episodes
from drive_il.scenarios import load_scenario


def _record(scenario, seeds, path, *, substeps: bool):
    (chunk,) = record_episodes(scenario, policy_factory("autopilot"), seeds, path, scene=True, label=False,
                               whole=True, substeps=substeps)  # fmt: skip
    return chunk.path


@pytest.fixture(scope="module")
def highway_logs(tmp_path_factory):
    """A 4-second autopilot episode of the shipped highway scenario, with and without sub-steps."""
    s = load_scenario("highway")
    scenario = s.model_copy(update={"road": s.road.model_copy(update={"duration_s": 4})})
    folder = tmp_path_factory.mktemp("substeps")
    return (scenario, _record(scenario, [12], folder / "plain.mcap", substeps=False),
            _record(scenario, [12], folder / "substeps.mcap", substeps=True))  # fmt: skip


def _same_decisions(plain: Track, simulated: Track) -> None:
    assert len(plain.worlds) == len(simulated.worlds)
    for a, b in zip(plain.worlds, simulated.worlds, strict=True):
        assert a.same_as(b) == (True, "")


def test_a_highway_log_with_substeps_has_every_physics_step_and_the_same_decisions(highway_logs):
    scenario, plain_path, path = highway_logs
    plain, track = read_track(plain_path, seed=12), read_track(path, seed=12)
    _same_decisions(plain, track)
    assert not plain.simulated and track.simulated
    decisions, per = len(track.worlds) - 1, scenario.road.simulation_hz // scenario.road.decision_hz
    assert [len(b) for b in track.between] == [per - 1] * decisions
    topics = info(path)["topics"]
    assert (
        topics[Topic.SUBSTEP_WORLD] == decisions * (per - 1)
        and Topic.SUBSTEP_WORLD not in info(plain_path)["topics"]
    )
    assert check_log(path) == []
    assert replay(path, episode=0, verify=True).divergence is None
    times = [p.time_s for p in poses(track)]
    assert np.allclose(np.diff(times), 1 / scenario.road.simulation_hz), "one frame per physics step"
    gif = Image.open(io.BytesIO(episode_gif(track)))
    assert gif.n_frames == decisions * per + 1, "every physics step, then the terminal world"


def test_the_simulated_frames_are_not_the_interpolated_ones(highway_logs):
    _, plain_path, path = highway_logs
    plain, track = read_track(plain_path, seed=12), read_track(path, seed=12)
    blended = [p.position_m[0] for p in poses(plain)]
    simulated = [p.position_m[0] for p in poses(track)]
    assert len(blended) == len(simulated)
    assert np.array_equal(blended[0], simulated[0]) and np.array_equal(blended[-1], simulated[-1])
    assert max(np.abs(a - b).max() for a, b in zip(blended, simulated, strict=True)) > 1e-3


def test_a_sumo_log_with_substeps_has_every_sumo_step(sumo_scenario_file, tmp_path):
    scenario = load_scenario(sumo_scenario_file())
    plain = read_track(_record(scenario, [3], tmp_path / "plain.mcap", substeps=False), seed=3)
    path = _record(scenario, [3], tmp_path / "substeps.mcap", substeps=True)
    track = read_track(path, seed=3)
    _same_decisions(plain, track)
    per = scenario.sumo.steps_per_decision
    assert sum(len(b) for b in track.between) == (len(track.worlds) - 1) * (per - 1)
    assert check_log(path) == []
    assert replay(path, episode=0, verify=True).divergence is None, "every SUMO step replays"
    assert len(list(poses(track))) == (len(track.worlds) - 1) * per + 1


def test_substep_worlds_are_drawn_as_they_are_and_the_camera_follows_their_times(make_world):
    worlds = [dataclasses.replace(make_world([[10.0 * k, 0.0]], step=k), time_s=float(k)) for k in range(3)]
    inside = [
        dataclasses.replace(make_world([[10.0 * k + 9.0, 3.0]], step=k), time_s=k + 0.5) for k in range(2)
    ]
    track = Track(seed=1, policy="p", collided=False, worlds=tuple(worlds), actions=("IDLE",) * 2,
                  drivers=("student",) * 2, reasons=("",) * 2, substeps=5, between=by_decision(inside, 2))  # fmt: skip
    assert track.fractions(1) == [0.0, 0.5]
    xs = [float(p.position_m[0, 0]) for p in poses(track)]
    assert xs == [0.0, 9.0, 10.0, 19.0, 20.0], "the logged worlds, not blends (a blend would say 5, 15)"
    assert len(frame_centres(track, camera_for(track.lanes))) == len(xs)
    assert by_decision([], 2) == ()
    blended = dataclasses.replace(track, between=())
    assert not blended.simulated and [float(p.position_m[0, 0]) for p in poses(blended)][1] == 2.0
    assert dataclasses.replace(blended, substeps=1).simulated, (
        "one physics step per decision: nothing in between"
    )


def test_replay_names_the_first_physics_step_that_differs(make_world):
    logged = [make_world([[float(j), 0.0]], step=3) for j in range(1, 3)]
    messages = [codec.world_message(w, episode=0, physics_step=j) for j, w in enumerate(logged, start=1)]
    lanes = logged[0].lanes
    assert substep_divergence(3, tuple(logged), messages, lanes) is None
    moved = (logged[0], make_world([[2.5, 0.0]], step=3))
    assert substep_divergence(3, moved, messages, lanes) == (3, "physics step 2: vehicles.position_m")
    assert substep_divergence(3, moved[:1], messages, lanes) == (
        3,
        "physics steps (1 re-simulated, 2 logged)",
    )


def test_collect_substeps_logs_every_physics_step(tmp_path):
    from drive_il.cli.main import main

    log = tmp_path / "c.mcap"
    args = ["collect", "highway", "--policy", "autopilot", "--episodes", "1", "--seed", "200000"]
    assert main([*args, "--out", str(log), "--no-scene", "--substeps"]) == 0
    topics = info(log)["topics"]
    assert topics[Topic.SUBSTEP_WORLD] == 4 * (topics[Topic.WORLD] - 1) and check_log(log) == []
