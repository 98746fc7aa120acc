"""Lane-slot features on hand-built kinematics observations."""

from __future__ import annotations

import numpy as np
import pytest

from drive_il.learning.features import (
    LAYOUTS,
    NO_GAP_M,
    FeatureMap,
    featurize,
    hold,
    lane_shift,
    lane_slots,
)
from drive_il.learning.kernels import SLOT_INPUTS, make_kernel


def observation(rows: list[tuple[float, float, float]], k: int = 5) -> np.ndarray:
    """Ego row (1 lane left, 22 m/s, 1 lane right), then (dx, dy, dvx) vehicles, zero-padded to K."""
    obs = np.zeros((1 + k, 5), np.float32)
    obs[0] = [1, 22.0, 0.1, 0.0, 1]
    for i, (dx, dy, dvx) in enumerate(rows, start=1):
        obs[i] = [1, dx, dy, dvx, 0.0]
    return obs


def slot_kernel(*, held: bool, feature_map: FeatureMap | None = None):
    """The driving student's C kernel with an identity network: its outputs are its lane slots, exactly."""
    feature_map = feature_map or (FeatureMap.HELD_LANE_SLOTS if held else FeatureMap.LANE_SLOTS)
    n = LAYOUTS[feature_map].inputs
    return make_kernel([[(np.eye(n, dtype=np.float32), np.zeros(n, np.float32))]], features=feature_map)


def driving_slots(frame: np.ndarray, kernel, width: int = SLOT_INPUTS) -> np.ndarray:
    """The ``(width,)`` lane slots the kernel computes for one frame (it carries the last frame itself)."""
    x = np.empty(width, np.float32)
    kernel.outputs(frame, x)
    return x


def test_slots_pick_the_nearest_ahead_and_behind_in_each_band():
    obs = observation([(40, 0.3, -5.0), (20, 0.0, -2.0), (-10, 0.2, 3.0), (15, -4.1, 0.0), (-30, 3.9, 1.0)])
    f = lane_slots(obs[None])[0]
    assert f.shape == (5 + 3 * 2 * 5,)
    ego, left, own, right = f[:5], f[5:15], f[15:25], f[25:35]
    assert ego.tolist() == pytest.approx([1, 22.0, 0.1, 0.0, 1])
    assert own.tolist() == pytest.approx([15, 2.0, 2 / 15, 1 / 16, 0, 5, 3.0, 0.6, 1 / 6, 0]), (
        "ahead: centres 20 m apart (15 m bumper to bumper), closing 2 m/s; behind: 10 m, gaining 3"
    )
    assert left[:5].tolist() == pytest.approx([10, 0.0, 0.0, 1 / 11, 0.0])
    assert left[5:].tolist() == pytest.approx([NO_GAP_M, 0.0, 0.0, 0.0, 0.0])
    assert right[0] == NO_GAP_M and right[5:7].tolist() == pytest.approx([25, 1.0])


def test_a_car_alongside_reads_as_close_even_when_it_falls_back():
    f = lane_slots(observation([(-2.0, 4.0, -5.7)])[None])[0]
    behind_right = f[30:35]
    assert behind_right.tolist() == pytest.approx([-3.0, -5.7, 0.0, 1.0, 0.6]), "overlapping by 3 m"


def test_a_car_beside_and_one_just_behind_read_differently():
    beside = lane_slots(observation([(-0.5, 4.0, -9.9)])[None])[0, 30:35]
    behind = lane_slots(observation([(-4.9, 4.0, -9.9)])[None])[0, 30:35]
    assert beside[3] == behind[3] == pytest.approx(1.0), "both touch the ego"
    assert beside[0] == pytest.approx(-4.5) and behind[0] == pytest.approx(-0.1)
    assert beside[4] == pytest.approx(0.9) and behind[4] == pytest.approx(0.02)


def test_absent_rows_are_ignored_and_the_scalar_path_agrees():
    rng = np.random.default_rng(0)
    batch = np.stack(
        [observation([tuple(rng.uniform([-50, -6, -5], [50, 6, 5])) for _ in range(3)]) for _ in range(50)]
    )
    batch[::3, 2, 0] = 0.0  # missed detections
    kernel = slot_kernel(held=False)
    singles = [driving_slots(o, kernel) for o in batch]
    np.testing.assert_allclose(lane_slots(batch), np.array(singles), rtol=1e-6)


def test_hold_keeps_a_car_missed_for_one_frame():
    seen = lane_slots(observation([(-2.0, 4.0, -5.7), (20, 0.0, -2.0)])[None])
    missed = lane_slots(observation([(20, 0.0, -2.0)])[None])
    held = hold(missed, seen)[0]
    assert held[30:35].tolist() == pytest.approx([-3.0, -5.7, 0.0, 1.0, 0.6]), "the car alongside is kept"
    assert held[15:20].tolist() == pytest.approx(missed[0, 15:20].tolist())
    assert hold(seen, missed)[0].tolist() == pytest.approx(seen[0].tolist()), (
        "a newly seen car counts at once"
    )


def test_two_frames_of_memory_keep_a_car_missed_twice_and_one_does_not():
    seen = observation([(-2.0, 4.0, -5.7), (20, 0.0, -2.0)])
    missed = observation([(20, 0.0, -2.0)])
    history = np.stack([missed, seen])[None]  # last frame missed it too; the one before saw it
    once = featurize(missed[None], FeatureMap.HELD_LANE_SLOTS, history)[0]
    twice = featurize(missed[None], FeatureMap.HELD2_LANE_SLOTS, history)[0]
    assert once[30] == NO_GAP_M, "one frame of memory: the lane reads free"
    assert twice[30:35].tolist() == pytest.approx([-3.0, -5.7, 0.0, 1.0, 0.6]), (
        "two: the car alongside is kept"
    )
    with pytest.raises(ValueError, match="holds 2 earlier frames"):
        featurize(missed[None], FeatureMap.HELD2_LANE_SLOTS, seen[None])


def test_the_aligned_hold_files_a_remembered_car_under_the_lane_the_ego_moved_beside():
    before = observation([(-2.0, 8.0, -5.7)])  # two lanes to +y: outside the narrow slots
    after = observation([])  # the ego moved one lane to +y; the car is missed now
    after[0, 0], after[0, 4] = 2, 0  # one more lane on its left, none on its right
    plain = featurize(after[None], FeatureMap.HELD_LANE_SLOTS, before[None])[0]
    aligned = featurize(after[None], FeatureMap.ALIGNED_LANE_SLOTS, before[None])[0]
    assert plain[30] == NO_GAP_M, "unaligned, the car two lanes over was never in a slot"
    assert aligned[30:35].tolist() == pytest.approx([-3.0, -5.7, 0.0, 1.0, 0.6]), (
        "aligned, it is the car alongside in the lane now beside the ego"
    )
    back = observation([(-2.0, 4.0, -5.7)])  # seen one lane to +y before the ego moved into that lane
    assert featurize(after[None], FeatureMap.ALIGNED_LANE_SLOTS, back[None])[0][20:25].tolist() == (
        pytest.approx([-3.0, -5.7, 0.0, 1.0, 0.6])
    ), "a car beside the ego's old lane is remembered in its own lane now"


def test_the_lane_shift_is_the_ego_s_move_and_zero_where_the_lane_count_changed():
    frame = observation([])
    moved_right, wider, ended = frame.copy(), frame.copy(), frame.copy()
    moved_right[0, 0], moved_right[0, 4] = 2, 0
    wider[0, 0] = 2  # a lane opened on the left: the ego did not move
    ended[0, 0], ended[0, 4] = 0, 0  # off the road's lanes: lanes_beside falls back to (0, 0)
    shifts = lane_shift(np.stack([moved_right, wider, ended, frame]), np.stack([frame] * 4))
    assert shifts.tolist() == [1.0, 0.0, 0.0, 0.0]


@pytest.mark.parametrize(
    "feature_map",
    [
        FeatureMap.HELD_LANE_SLOTS,
        FeatureMap.HELD_WIDE_SLOTS,
        FeatureMap.HELD2_LANE_SLOTS,
        FeatureMap.ALIGNED_LANE_SLOTS,
        FeatureMap.TRACKED_LANE_SLOTS,
    ],
)
def test_a_driving_student_holds_like_the_training_features(feature_map):
    from drive_il.recording.dataset import history_of

    rng = np.random.default_rng(1)
    frames = np.stack(
        [observation([tuple(rng.uniform([-50, -10, -5], [50, 10, 5])) for _ in range(4)]) for _ in range(12)]
    )
    frames[:, 1:, 4] = rng.uniform(-2, 2, frames[:, 1:, 4].shape)  # lateral speeds
    frames[::4, 2, 0] = 0.0  # missed detections
    frames[1::4, 2, 0] = 0.0  # ... twice in a row
    frames[:, 0, 0] = [1, 1, 2, 2, 1, 0, 0, 1, 2, 1, 1, 0]  # lane changes (lanes on the ego's left)
    frames[:, 0, 4] = 2 - frames[:, 0, 0]  # ... on a road of three lanes
    frames[6:8, 0, 4] += 1  # but for two frames of four lanes (the shift is 0 across a change of count)
    frames[3, 1, 2] = np.nan  # a garbled row: no lane band, ignored everywhere
    batch = featurize(frames, feature_map, history_of(frames))
    kernel = slot_kernel(held=True, feature_map=feature_map)
    scalar = [driving_slots(frame, kernel, LAYOUTS[feature_map].inputs) for frame in frames]
    np.testing.assert_allclose(batch, np.stack(scalar), rtol=1e-6)


def test_wide_slots_see_two_lanes_over_and_who_closes_sideways():
    obs = observation([(10.0, 8.0, -1.0), (-6.0, -4.0, 0.0)])
    obs[1, 4] = -1.5  # two lanes to +y, moving towards the ego
    obs[2, 4] = -0.5  # one lane to -y, moving away
    f = featurize(obs[None], FeatureMap.HELD_WIDE_SLOTS)[0]
    per = LAYOUTS[FeatureMap.HELD_WIDE_SLOTS].per_slot
    ahead_two_over = 5 + per * 8  # band +2, ahead
    behind_one_over = 5 + per * 3  # band -1, behind
    assert f[ahead_two_over : ahead_two_over + per].tolist() == pytest.approx(
        [5.0, 1.0, 0.2, 1 / 6, 0.0, 1.5]
    )
    assert f[behind_one_over + per - 1] == pytest.approx(-0.5)
    assert len(f) == 5 + per * 10


def test_lane_slots_on_logs_of_another_sensor_are_one_line():
    """The scenario check catches a lidar scenario; logs recorded with lidar meet this check in training."""
    from drive_il.config import LidarSensorConfig
    from drive_il.errors import PolicyError
    from drive_il.learning.features import check_feature_map
    from drive_il.sensors import make_sensor

    lidar = make_sensor(LidarSensorConfig(beams=16)).spec
    with pytest.raises(PolicyError, match="reads the kinematics object list, not a lidar sensor"):
        check_feature_map(FeatureMap.HELD_WIDE_SLOTS, lidar, name="s")
    check_feature_map(FeatureMap.RAW, lidar, name="s")


def moving(rows: list[tuple[float, float, float, float]], *, lanes_left: int = 1, k: int = 5) -> np.ndarray:
    """An observation of (dx, dy, dvx, dvy) vehicles, the ego ``lanes_left`` lanes from the left of three."""
    obs = np.zeros((1 + k, 5), np.float32)
    obs[0] = [lanes_left, 22.0, 0.1, 0.0, 2 - lanes_left]
    for i, row in enumerate(rows, start=1):
        obs[i] = [1, *row]
    return obs


def cars(tracked: np.ndarray) -> np.ndarray:
    """The tracks of one :func:`track` output, ``(tracks, 4)``: dx, dy, dvx, dvy each."""
    return tracked[1:][tracked[1:, 0] > 0.5, 1:]


def test_a_missed_car_coasts_to_where_its_relative_velocity_takes_it():
    from drive_il.learning.features import track

    before = moving([(20.0, 0.2, -5.0, 0.5), (-30.0, 4.0, 2.0, 0.0)])
    now = moving([(-28.1, 3.9, 2.1, 0.0)])  # the car ahead is missed
    np.testing.assert_allclose(
        cars(track([before[None], now[None]])[0]),
        [[15.0, 0.7, -5.0, 0.5], [-28.1, 3.9, 2.1, 0.0]],
        rtol=1e-6,
        err_msg="coasted 1 s at (-5, 0.5) m/s; the car behind continues its track with its new measurement",
    )
    slots = featurize(now[None], FeatureMap.TRACKED_LANE_SLOTS, before[None])[0]
    assert slots[15:17].tolist() == pytest.approx([10.0, 5.0]), "the slot ahead: 15 m centres, closing 5 m/s"
    held = featurize(now[None], FeatureMap.HELD_LANE_SLOTS, before[None])[0]
    assert held[15] == pytest.approx(15.0), "the hold reads it where it was, 5 m further than it is"


def test_a_coasted_car_keeps_its_speed_while_the_ego_changes_its_own():
    """Validation seed 200090: the ego sped up by 4 m/s, and the car it then missed was coasted 2.7 m too far."""
    from drive_il.learning.features import track

    before = moving([(20.0, -4.0, 0.0, 0.0)])
    now = moving([])
    now[0, 1] = before[0, 1] + 4.0  # the ego is 4 m/s faster: the car, as fast as before, falls back
    np.testing.assert_allclose(
        cars(track([before[None], now[None]])[0]), [[18.0, -4.0, -4.0, 0.0]], rtol=1e-6,
        err_msg="the mean relative speed over the second is -2 m/s, and -4 m/s at its end",
    )  # fmt: skip


def test_a_car_seen_again_is_one_track_whatever_its_row():
    from drive_il.learning.features import track

    before = moving([(10.0, 0.0, -3.0, 0.0), (12.0, 4.0, 1.0, 0.0), (-8.0, -4.0, 0.0, 0.0)])
    now = moving(
        [(13.4, 3.6, 1.2, 0.0), (-7.5, -4.2, 0.1, 0.0), (6.6, 0.3, -3.1, 0.0)]
    )  # rows reordered, noisy
    assert sorted(cars(track([before[None], now[None]])[0]).tolist()) == sorted(now[1:4, 1:].tolist()), (
        "three cars, three tracks, each its new measurement: no coasted copy beside a detection"
    )


def test_tracks_follow_the_ego_s_lane_change():
    """At 1 Hz a lane change starts and ends between two frames: the cars' lateral speeds do not show it."""
    from drive_il.learning.features import track

    before = moving([(-3.0, 4.0, 0.5, 0.0)], lanes_left=1)
    now = moving([(-2.5, 0.1, 0.5, 0.0)], lanes_left=2)  # the ego moved a lane to +y, beside-behind to behind
    now[0, 2] = 0.3
    np.testing.assert_array_equal(cars(track([before[None], now[None]])[0]), now[1:2, 1:])
    missed = moving([], lanes_left=2)
    missed[0, 2] = 0.3
    np.testing.assert_allclose(
        cars(track([before[None], missed[None]])[0]),
        [[-2.5, -0.2, 0.5, 0.0]],
        rtol=1e-6,
        atol=1e-6,
        err_msg="coasted into the lane the ego is now in: 4 m less the ego's 4.2 m move across the road",
    )


def test_an_episode_s_repeated_first_frame_starts_the_tracks_and_tracks_live_as_long_as_the_window():
    from drive_il.learning.features import track

    first = moving([(20.0, 0.0, -5.0, 0.0)])
    np.testing.assert_array_equal(
        cars(track([first[None]] * 3)[0]), first[1:2, 1:], "frames alike: 0 s apart"
    )
    gone, still_gone = moving([]), moving([])
    still_gone[0, 2] = 0.2  # a new frame: the ego's lateral offset reads differently
    np.testing.assert_array_equal(
        cars(track([first[None], gone[None], still_gone[None]])[0]), [[10.0, 0.0, -5.0, 0.0]]
    )
    np.testing.assert_array_equal(
        cars(track([first[None], first[None], gone[None], still_gone[None]])[0]),
        [[10.0, 0.0, -5.0, 0.0]],
        "the repeated first frame is no time: two missed seconds",
    )
    np.testing.assert_array_equal(
        cars(track([first[None], gone[None], gone[None]])[0]), [[15.0, 0.0, -5.0, 0.0]]
    )


def test_a_driving_tracker_agrees_with_the_training_features_on_moving_traffic():
    """Cars that move as the tracker predicts, roughly, with noise, dropouts, and a lane change of the ego."""
    from drive_il.learning.features import track
    from drive_il.recording.dataset import history_of

    rng = np.random.default_rng(3)
    start = rng.uniform([-50, -1, -5, -0.3], [50, 1, 5, 0.3], (8, 4))
    start[:, 1] += 4.0 * rng.integers(-1, 2, 8)
    frames = []
    for t in range(40):
        lanes_left = 1 if t < 20 else 2
        truth = start + t * np.c_[start[:, 2:], np.zeros((8, 2))]
        truth[:, 1] -= 4.0 * (lanes_left - 1)
        seen = (rng.random(8) > 0.2) & (np.hypot(truth[:, 0], truth[:, 1]) < 60)
        order = np.argsort(np.hypot(truth[:, 0], truth[:, 1]))
        rows = [tuple(truth[i] + rng.normal(0, [0.5, 0.5, 0.3, 0.3])) for i in order if seen[i]][:5]
        frames.append(moving(rows, lanes_left=lanes_left))
        frames[-1][0, 1] += rng.normal(0.0, 1.5)  # the ego's speed changes, and coasting minds it
    frames = np.stack(frames)
    frames[10] = frames[9]  # a repeated frame, as a delayed sensor gives one
    tracked = track([history_of(frames)[:, 0], frames])
    coasted = (tracked[:, 1:, 0] > 0.5).sum(1) - (frames[:, 1:, 0] > 0.5).sum(1)
    assert coasted.sum() >= 10, "the sequence exercises coasting"
    batch = featurize(frames, FeatureMap.TRACKED_LANE_SLOTS, history_of(frames))
    kernel = slot_kernel(held=True, feature_map=FeatureMap.TRACKED_LANE_SLOTS)
    np.testing.assert_allclose(
        batch, np.stack([driving_slots(f, kernel) for f in frames]), rtol=1e-6, atol=1e-6
    )
    kernel.reset()
    assert (
        driving_slots(frames[30], kernel).tolist()
        == featurize(frames[30:31], FeatureMap.LANE_SLOTS)[0].tolist()
    )


def test_a_first_frame_with_a_garbled_row_is_still_no_time():
    """NaN equals NaN for the repeated-frame rule: else the first frame's fast car would be a second track."""
    from drive_il.learning.features import track

    first = moving([(30.0, 0.0, -10.0, 0.0)])
    first[4, 2] = np.nan  # an empty row, garbled
    np.testing.assert_array_equal(cars(track([first[None], first[None]])[0]), first[1:2, 1:])
    kernel = slot_kernel(held=True, feature_map=FeatureMap.TRACKED_LANE_SLOTS)
    expected = featurize(first[None], FeatureMap.TRACKED_LANE_SLOTS)[0]
    np.testing.assert_array_equal(driving_slots(first, kernel), expected)
    assert expected[15] == pytest.approx(25.0), "the car ahead, 30 m centre to centre, once"


def test_the_default_is_the_tracker_at_one_decision_a_second_and_the_hold_at_other_rates():
    from drive_il.config import LidarSensorConfig
    from drive_il.learning.features import default_feature_map
    from drive_il.scenarios import load_scenario
    from drive_il.sensors import make_sensor

    objects = make_sensor(load_scenario("highway").sensor).spec
    assert default_feature_map(objects, decision_hz=1) is FeatureMap.TRACKED_LANE_SLOTS
    assert default_feature_map(objects, decision_hz=5) is FeatureMap.HELD_LANE_SLOTS
    assert default_feature_map(make_sensor(LidarSensorConfig(beams=16)).spec, decision_hz=1) is FeatureMap.RAW
