from __future__ import annotations

import math

import numpy as np
import pytest

from drive_il.config import KinematicsSensorConfig
from drive_il.sensors.kinematics import KinematicsSensor, nearest_visible

EXACT = {"position_noise_m": 0.0, "velocity_noise_mps": 0.0, "dropout": 0.0}


def sensor(**settings) -> KinematicsSensor:
    s = KinematicsSensor(KinematicsSensorConfig(**settings))
    s.reset(np.random.default_rng(0))
    return s


def test_output_is_float32_with_the_spec_shape(make_world):
    s = sensor(vehicles=3)
    out = s.observe(make_world([[0, 0], [10, 0]], speeds=[20, 25]))
    assert out.dtype == np.float32
    assert out.shape == s.spec.shape == (4, 5)
    assert len(s.spec.names) == len(s.spec.units) == math.prod(s.spec.shape)
    assert s.spec.names[:5] == (
        "ego.lanes_left",
        "ego.speed_mps",
        "ego.lateral_offset_m",
        "ego.heading_error_rad",
        "ego.lanes_right",
    )
    assert s.spec.names[5:10] == ("veh1.presence", "veh1.dx_m", "veh1.dy_m", "veh1.dvx_mps", "veh1.dvy_mps")
    assert s.spec.sensor == "kinematics"


def test_ego_row_is_odometry(make_world):
    s = sensor(**EXACT)
    world = make_world(
        [[0, 0], [10, 0]],
        headings=[3.0, 0.0],
        speeds=[21.5, 0.0],
        lateral_offsets=[-0.7, 0],
        lane_headings=[-3.0, 0],
    )
    ego = s.observe(world)[0]
    assert ego[0] == 0.0 and ego[4] == 0.0, "one lane: none beside it"
    assert ego[1] == pytest.approx(21.5)
    assert ego[2] == pytest.approx(-0.7)
    assert ego[3] == pytest.approx(6.0 - 2 * math.pi, abs=1e-6)
    assert ego[4] == 0.0


def test_vehicles_beyond_range_are_not_reported(make_world):
    s = sensor(range_m=50.0, vehicles=3, **EXACT)
    out = s.observe(make_world([[0, 0], [49.0, 0], [0, -50.5], [-30, 40.1]]))
    assert out[1, :3] == pytest.approx([1.0, 49.0, 0.0])
    assert not out[2:].any()


def test_k_nearest_sorted_nearest_first_then_zero_padding(make_world):
    s = sensor(vehicles=5, **EXACT)
    out = s.observe(make_world([[0, 0], [30, 0], [-10, 0], [0, 20]]))
    assert out[1:4, 0].tolist() == [1.0, 1.0, 1.0]
    assert out[1:4, 1:3] == pytest.approx(np.array([[-10, 0], [0, 20], [30, 0]]))
    assert not out[4:].any()


def test_only_k_vehicles_are_reported(make_world):
    s = sensor(vehicles=2, **EXACT)
    out = s.observe(make_world([[0, 0], [40, 0], [5, 0], [-15, 0], [25, 0]]))
    assert out[1:, 1].tolist() == [5.0, -15.0]


def test_nearest_visible_breaks_ties_by_input_order():
    distance = np.array([5.0, 3.0, 5.0, 3.0, 99.0])
    visible = np.array([True, True, True, False, True])
    assert nearest_visible(distance, visible, range_m=10.0, k=3).tolist() == [1, 0, 2]


def test_relative_velocity_is_other_minus_ego_in_the_ego_frame(make_world):
    s = sensor(**EXACT)
    world = make_world([[0, 0], [0, 10]], headings=[math.pi / 2, 0.0], speeds=[20.0, 5.0])
    row = s.observe(world)[1]
    # Ego drives along +y at 20 m/s; the other along +x at 5 m/s, which is the ego's -y.
    assert row[1:] == pytest.approx([10.0, 0.0, -20.0, -5.0], abs=1e-5)


def test_vehicle_ahead_of_an_ego_heading_90_degrees_is_at_positive_dx(make_world):
    s = sensor(**EXACT)
    row = s.observe(make_world([[3, 4], [3, 24]], headings=[math.pi / 2, math.pi / 2]))[1]
    assert row[1] == pytest.approx(20.0, abs=1e-5)
    assert row[2] == pytest.approx(0.0, abs=1e-5)


def _transformed(make_world, positions, headings, speeds, lane_headings, angle, shift):
    c, s = math.cos(angle), math.sin(angle)
    rotated = np.asarray(positions, dtype=float) @ np.array([[c, s], [-s, c]]) + shift
    return make_world(
        rotated,
        headings=np.asarray(headings) + angle,
        speeds=speeds,
        lateral_offsets=[0.4, 0, 0, 0],
        lane_headings=np.asarray(lane_headings) + angle,
    )


@pytest.mark.parametrize(
    ("angle", "shift"), [(0.7, (100.0, -40.0)), (-2.5, (-3.0, 8.0)), (math.pi, (0.0, 0.0))]
)
def test_rigid_motion_of_the_whole_world_leaves_the_output_unchanged(make_world, angle, shift):
    positions = [[0, 0], [12, 3.5], [-20, -4], [5, 30]]
    headings = [0.1, -0.2, 0.05, 1.2]
    speeds = [25.0, 20.0, 30.0, 8.0]
    lane_headings = [0.0, 0.0, 0.0, 0.0]
    base = sensor(**EXACT).observe(
        _transformed(make_world, positions, headings, speeds, lane_headings, 0.0, 0.0)
    )
    moved = sensor(**EXACT).observe(
        _transformed(make_world, positions, headings, speeds, lane_headings, angle, np.asarray(shift))
    )
    np.testing.assert_allclose(moved, base, atol=2e-4)
    assert base[1:4, 0].tolist() == [1.0, 1.0, 1.0]


def test_position_and_velocity_noise_have_the_configured_sigma(make_world):
    s = KinematicsSensor(
        KinematicsSensorConfig(vehicles=4, position_noise_m=0.5, velocity_noise_mps=0.3, dropout=0)
    )
    s.reset(np.random.default_rng(1))
    world = make_world([[0, 0], [10, 0], [0, 15], [-20, 0], [0, -25]], speeds=[20, 22, 18, 25, 20])
    truth = sensor(vehicles=4, **EXACT).observe(world)
    errors = np.stack([s.observe(world) - truth for _ in range(5000)])
    dx, dvx = errors[:, 1:, 1].ravel(), errors[:, 1:, 3].ravel()
    assert dx.size == 20000
    assert np.std(dx) == pytest.approx(0.5, rel=0.03)
    assert abs(np.mean(dx)) < 4 * 0.5 / math.sqrt(dx.size)
    assert np.std(dvx) == pytest.approx(0.3, rel=0.03)
    assert np.std(errors[:, 0, 1]) == pytest.approx(0.3, rel=0.1)
    assert np.std(errors[:, 0, 2]) == pytest.approx(0.5, rel=0.1)
    assert not errors[:, :, 0].any(), "presence is never noisy"
    assert not errors[:, 0, 3].any(), "heading error is exact"


def test_dropout_rate_matches_the_configured_probability(make_world):
    p, vehicles, steps = 0.2, 10, 2000
    s = KinematicsSensor(
        KinematicsSensorConfig(vehicles=vehicles, dropout=p, position_noise_m=0, velocity_noise_mps=0)
    )
    s.reset(np.random.default_rng(2))
    world = make_world([[0, 0]] + [[5.0 * (i + 1), 0] for i in range(vehicles)])
    seen = np.stack([s.observe(world)[1:, 0] for _ in range(steps)])
    n = vehicles * steps
    missed = 1.0 - seen.sum() / n
    assert abs(missed - p) < 4 * math.sqrt(p * (1 - p) / n)


def test_a_dropped_vehicle_frees_its_row_for_the_next_one(make_world):
    s = KinematicsSensor(
        KinematicsSensorConfig(vehicles=1, dropout=0.5, position_noise_m=0, velocity_noise_mps=0)
    )
    s.reset(np.random.default_rng(3))
    world = make_world([[0, 0], [10, 0], [20, 0]])
    rows = np.stack([s.observe(world)[1] for _ in range(4000)])
    far = np.mean(rows[:, 0] * (rows[:, 1] == 20.0))
    empty = np.mean(rows[:, 0] == 0.0)
    assert set(np.unique(rows[rows[:, 0] == 1, 1])) == {10.0, 20.0}
    assert far == pytest.approx(0.25, abs=0.03)
    assert empty == pytest.approx(0.25, abs=0.03)
    assert not rows[rows[:, 0] == 0].any()


def _moving_worlds(make_world, steps=6):
    return [make_world([[0, 0], [10.0 + 3 * t, 1.0]], speeds=[20.0 + t, 15.0], step=t) for t in range(steps)]


def test_latency_returns_the_measurement_from_latency_steps_ago(make_world):
    worlds = _moving_worlds(make_world)
    now = sensor(**EXACT)
    late = sensor(latency_steps=2, **EXACT)
    exact = [now.observe(w) for w in worlds]
    delayed = [late.observe(w) for w in worlds]
    for t in range(len(worlds)):
        np.testing.assert_array_equal(delayed[t], exact[max(t - 2, 0)])


def test_reset_clears_the_latency_buffer(make_world):
    worlds = _moving_worlds(make_world)
    late = sensor(latency_steps=2, **EXACT)
    for w in worlds:
        late.observe(w)
    late.reset(np.random.default_rng(0))
    np.testing.assert_array_equal(late.observe(worlds[0]), sensor(**EXACT).observe(worlds[0]))


def test_noisy_latency_is_the_noisy_measurement_of_the_earlier_step(make_world):
    worlds = _moving_worlds(make_world)
    now, late = (
        KinematicsSensor(KinematicsSensorConfig()),
        KinematicsSensor(KinematicsSensorConfig(latency_steps=2)),
    )
    now.reset(np.random.default_rng(4))
    late.reset(np.random.default_rng(4))
    exact = [now.observe(w) for w in worlds]
    delayed = [late.observe(w) for w in worlds]
    for t in range(2, len(worlds)):
        np.testing.assert_array_equal(delayed[t], exact[t - 2])


def _sequence(make_world, seed):
    s = KinematicsSensor(KinematicsSensorConfig(dropout=0.3, latency_steps=1))
    s.reset(np.random.default_rng(seed))
    return np.stack([s.observe(w) for w in _moving_worlds(make_world, steps=20)])


def test_same_seed_same_sequence_different_seed_different(make_world):
    np.testing.assert_array_equal(_sequence(make_world, 7), _sequence(make_world, 7))
    assert not np.array_equal(_sequence(make_world, 7), _sequence(make_world, 8))


def test_the_ego_alone_gives_an_all_padding_object_list(make_world):
    out = sensor(vehicles=3).observe(make_world([[0, 0]], speeds=[10.0]))
    assert out[0, 0] == 0.0
    assert not out[1:].any()


def test_observe_before_reset_is_refused(make_world):
    with pytest.raises(RuntimeError, match="reset"):
        KinematicsSensor(KinematicsSensorConfig()).observe(make_world([[0, 0]]))


def test_reset_needs_a_generator():
    with pytest.raises(TypeError, match="Generator"):
        KinematicsSensor(KinematicsSensorConfig()).reset(0)  # type: ignore[arg-type]


def test_ego_row_counts_the_lanes_beside_it():
    from experts.conftest import Car, road_world

    s = sensor(**EXACT)
    s.reset(np.random.default_rng(0))
    assert tuple(s.observe(road_world(Car(0, 1, 20.0), []))[0, [0, 4]]) == (1.0, 1.0)
    s.reset(np.random.default_rng(0))
    assert tuple(s.observe(road_world(Car(0, 0, 20.0), []))[0, [0, 4]]) == (0.0, 2.0)
