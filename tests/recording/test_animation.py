"""Episode animations: interpolation and the fixed camera on synthetic worlds, and GIFs drawn from a real log."""

from __future__ import annotations

import dataclasses
import io
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from drive_il.learning.gates import TakeoverReason
from drive_il.policies.registry import policy_factory
from drive_il.recording.animation import Track, blend_angle, pose_at, pose_between, poses, read_track
from drive_il.recording.camera import (
    BAND_PX,
    WIDTH_PX,
    camera_for,
    frame_centres,
    road_centre,
    smooth,
    to_screen,
)
from drive_il.recording.clip_files import durations_ms, episode_gif, last_frame_png, side_by_side_gif
from drive_il.recording.drawing import EDGE, MIXING, draw_frame, overlay_text, road_art
from drive_il.recording.reader import LogError, info
from drive_il.recording.writer import Topic
from drive_il.rollout.collection import record_episodes
from drive_il.scenarios import load_scenario
from drive_il.sim.world import Lane

THREE_LANES = tuple(
    Lane(id=k, key=f"a->b:{k}", segment="a->b", index_in_segment=k,
         centerline_m=np.array([[0.0, 4.0 * k], [2000.0, 4.0 * k]]), width_m=4.0, speed_limit_mps=30.0,
         length_m=2000.0)
    for k in range(3)
)  # fmt: skip


@pytest.fixture
def world(make_world):
    """``world(positions, step=0, speeds=None)``: a hand-built world on three straight lanes."""

    def build(positions, *, step: int = 0, speeds=None):
        return dataclasses.replace(make_world(positions, speeds=speeds, step=step), lanes=THREE_LANES)

    return build


def _track(worlds, *, drivers=None, reasons=None, collided=False, substeps=5) -> Track:
    n = len(worlds) - 1
    return Track(seed=7, policy="student", collided=collided, worlds=tuple(worlds), actions=("IDLE",) * n,
                 drivers=tuple(drivers or ["student"] * n), reasons=tuple(reasons or [""] * n),
                 substeps=substeps)  # fmt: skip


def test_angles_blend_the_short_way_round():
    a, b = np.array([np.pi - 0.1]), np.array([-np.pi + 0.1])
    assert abs(abs(blend_angle(a, b, 0.5)[0]) - np.pi) < 1e-12
    assert blend_angle(np.array([0.0]), np.array([0.2]), 0.25)[0] == pytest.approx(0.05)


def test_in_between_frames_match_vehicles_by_id(world):
    before = world([[0.0, 0.0], [50.0, 4.0]], speeds=[20.0, 10.0])
    after = world([[20.0, 4.0], [60.0, 4.0]], speeds=[30.0, 10.0], step=1)
    after = dataclasses.replace(
        after, vehicles=dataclasses.replace(after.vehicles, id=np.array([0, 9], dtype=np.int64))
    )
    pose = pose_between(before, after, 0.25, step=0)
    assert pose.position_m[0].tolist() == pytest.approx([5.0, 1.0])
    assert pose.ego_speed_mps == pytest.approx(22.5) and pose.time_s == pytest.approx(0.25)
    assert pose.position_m[1].tolist() == [50.0, 4.0], "a vehicle gone by the next world stays where it was"


def test_an_episode_plays_substeps_per_decision_and_ends_on_its_last_world(world):
    worlds = [world([[25.0 * k, 0.0]], step=k) for k in range(4)]
    frames = list(poses(_track(worlds)))
    assert len(frames) == 3 * 5 + 1
    assert [f.position_m[0, 0] for f in frames[:6]] == pytest.approx([0, 5, 10, 15, 20, 25])
    assert frames[-1].final and not any(f.final for f in frames[:-1])
    assert frames[-1].position_m[0].tolist() == [75.0, 0.0]


def _edge_rows(picture: np.ndarray) -> list[int]:
    return [int(r) for r in np.where((picture == EDGE).all(axis=2).sum(axis=1) > 100)[0]]


def test_the_camera_does_not_move_sideways_when_the_ego_changes_lanes(world):
    track = _track([world([[100.0, 0.0]]), world([[125.0, 8.0]], step=1)])
    camera, art = camera_for(THREE_LANES), road_art(THREE_LANES)
    top = draw_frame(pose_at(track.worlds[0], step=0), track, art, camera)
    bottom = draw_frame(pose_at(track.worlds[1], step=0), track, art, camera)
    assert _edge_rows(top) == _edge_rows(bottom) and len(_edge_rows(top)) == 2, (
        "the road's outer edges stay put"
    )
    assert top.shape == bottom.shape


def test_the_overlay_says_who_drives_why_and_marks_the_crash(world):
    worlds = [world([[0.0, 0.0]], step=k) for k in range(4)]
    reasons = ["", TakeoverReason.LOW_TTC.value, MIXING]
    track = _track(worlds, drivers=["student", "expert", "expert"], reasons=reasons, collided=True)
    texts = [overlay_text(pose_at(worlds[k], step=k), track) for k in range(3)]
    assert "student drives" in texts[0] and "expert drives (takeover: low_ttc)" in texts[1]
    assert "expert drives (beta mixing)" in texts[2]
    assert "CRASH" in overlay_text(pose_at(worlds[3], step=2, final=True), track)
    assert "t  1.0 s" in texts[1] and "m/s" in texts[1] and "IDLE" in texts[1]
    camera, art = camera_for(THREE_LANES), road_art(THREE_LANES)
    shaded = draw_frame(pose_at(worlds[1], step=1), track, art, camera)
    mixing = draw_frame(pose_at(worlds[2], step=2), track, art, camera)
    plain = draw_frame(pose_at(worlds[0], step=0), track, art, camera)
    assert not np.array_equal(shaded[60], plain[60]), "a takeover shades the road"
    assert np.array_equal(mixing[60], plain[60]), "beta mixing is not a takeover"


def test_the_last_frame_is_held():
    assert durations_ms(3, 200.0) == [200, 200, 2000]
    assert durations_ms(0, 200.0) == []


@pytest.fixture(scope="module")
def real_log(tmp_path_factory) -> Path:
    """Two 4-second autopilot episodes of the shipped highway scenario, recorded without labels."""
    s = load_scenario("highway")
    scenario = s.model_copy(update={"road": s.road.model_copy(update={"duration_s": 4})})
    (chunk,) = record_episodes(scenario, policy_factory("autopilot"), [11, 12],
                               tmp_path_factory.mktemp("anim") / "clips.mcap", scene=True, label=False,
                               whole=True)  # fmt: skip
    return chunk.path


def test_a_gif_from_a_real_log_plays_at_the_simulation_rate(real_log):
    track = read_track(real_log, seed=12)
    assert track.seed == 12 and track.substeps == 5 and len(track.worlds) == 5
    gif = Image.open(io.BytesIO(episode_gif(track, label="autopilot")))
    assert gif.n_frames == 4 * 5 + 1
    gif.seek(1)
    assert gif.info["duration"] == 200, "5 Hz physics: 200 ms a frame"
    png = Image.open(io.BytesIO(last_frame_png(track)))
    assert png.size == (gif.width, gif.height)
    both = Image.open(io.BytesIO(side_by_side_gif([track, read_track(real_log, seed=11)], ["a", "b"])))
    assert both.height > 2 * gif.height and both.n_frames == gif.n_frames


def test_clip_logs_carry_no_labels_but_the_scene_and_the_ego_frame(real_log):
    topics = info(real_log)["topics"]
    assert Topic.EXPERT_LABEL not in topics and topics[Topic.SCENE] == topics[Topic.WORLD]
    assert topics[Topic.EGO_FRAME] == topics[Topic.SCENE]


def test_a_seed_the_log_lacks_is_one_log_error(real_log):
    with pytest.raises(LogError, match="no complete episode with seed 99"):
        read_track(real_log, seed=99)


def test_a_wide_network_follows_the_road_centre_which_a_lane_change_does_not_move(world):
    ramp = (*THREE_LANES[:2], Lane(id=2, key="r", segment="ramp", index_in_segment=0,
                                   centerline_m=np.array([[300.0, 8.0], [600.0, 170.0]]), width_m=4.0,
                                   speed_limit_mps=20.0, length_m=340.0))  # fmt: skip
    assert camera_for(ramp).y_m is None and camera_for(THREE_LANES).y_m is not None
    left = dataclasses.replace(world([[100.0, 0.0]]), lanes=ramp)
    right = dataclasses.replace(world([[110.0, 4.0]]), lanes=ramp)
    right = dataclasses.replace(
        right, vehicles=dataclasses.replace(right.vehicles, lane_id=np.array([1], np.int32))
    )
    assert road_centre(left).tolist() == pytest.approx([100.0, 2.0])
    assert road_centre(right).tolist() == pytest.approx([110.0, 2.0]), "same segment: the same centre line"
    straight = np.stack([np.linspace(0, 100, 9), np.full(9, 2.0)], axis=1)
    assert smooth(straight) == pytest.approx(straight), "a straight drive is followed exactly"
    bend = smooth(np.array([[0.0, 0.0], [10.0, 0.0], [20.0, 0.0], [30.0, 10.0], [40.0, 10.0], [50.0, 10.0]]))
    assert 0.0 < bend[2, 1] < bend[3, 1] < 10.0, "a jump between segments glides"


def test_frames_centre_on_the_road_and_keep_the_ego_in_the_picture(world):
    ramp_world = [dataclasses.replace(world([[100.0 + 25 * k, 0.0]], step=k), lanes=(
        *THREE_LANES, Lane(id=3, key="r", segment="ramp", index_in_segment=0,
                           centerline_m=np.array([[300.0, 8.0], [600.0, 170.0]]), width_m=4.0,
                           speed_limit_mps=20.0, length_m=340.0))) for k in range(3)]  # fmt: skip
    track = _track(ramp_world)
    camera = camera_for(track.lanes)
    centres = frame_centres(track, camera)
    assert len(centres) == len(list(poses(track)))
    for pose, centre in zip(poses(track), centres, strict=True):
        x, y = to_screen(pose.position_m[:1], centre, camera)[0]
        assert 0 < x < WIDTH_PX and BAND_PX < y < BAND_PX + camera.height_px


def test_past_the_end_of_its_lane_the_ego_is_the_centre(world):
    beyond = world([[2500.0, 4.0]])
    assert road_centre(beyond).tolist() == [2500.0, 4.0]
