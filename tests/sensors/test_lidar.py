from __future__ import annotations

import math

import numpy as np
import pytest

from drive_il.config import LidarSensorConfig
from drive_il.sensors.lidar import LidarSensor, beam_angles, ray_box_distances


def sensor(**settings) -> LidarSensor:
    settings.setdefault("range_noise_m", 0.0)
    s = LidarSensor(LidarSensorConfig(**settings))
    s.reset(np.random.default_rng(0))
    return s


def test_output_is_float32_with_the_spec_shape(make_world):
    s = sensor(beams=16)
    out = s.observe(make_world([[0, 0], [20, 0]]))
    assert out.dtype == np.float32
    assert out.shape == s.spec.shape == (16,)
    assert len(s.spec.names) == math.prod(s.spec.shape)
    assert s.spec.names[0] == "beam00.range_m" and s.spec.names[-1] == "beam15.range_m"
    assert set(s.spec.units) == {"m"}


def test_empty_beams_return_range(make_world):
    out = sensor(beams=8, range_m=50.0).observe(make_world([[0, 0]]))
    assert out.tolist() == [50.0] * 8


def test_vehicle_straight_ahead_is_hit_on_its_rear_face_by_beam_0(make_world):
    out = sensor(beams=8, range_m=60.0).observe(make_world([[0, 0], [20, 0]], lengths=[5, 5]))
    assert out[0] == pytest.approx(17.5, abs=1e-4)
    assert (out[1:] == 60.0).all()


def test_beam_0_follows_the_ego_heading(make_world):
    out = sensor(beams=8).observe(make_world([[5, 5], [5, 25]], headings=[math.pi / 2, math.pi / 2]))
    assert out[0] == pytest.approx(17.5, abs=1e-4)
    assert (out[1:] == 60.0).all()


def test_beam_index_grows_counter_clockwise(make_world):
    out = sensor(beams=4).observe(make_world([[0, 0], [0, 20], [-30, 0]]))
    # Beam 1 points along +y (hits the side of a 2 m wide car at 19 m), beam 2 backwards (17.5 m).
    assert out == pytest.approx([60.0, 19.0, 27.5, 60.0], abs=1e-4)


def test_box_orientation_matters(make_world):
    sideways = sensor(beams=8).observe(make_world([[0, 0], [20, 0]], headings=[0.0, math.pi / 2]))
    assert sideways[0] == pytest.approx(19.0, abs=1e-4)


def test_nearer_vehicle_shadows_a_farther_one(make_world):
    out = sensor(beams=8).observe(make_world([[0, 0], [40, 0], [15, 0]]))
    assert out[0] == pytest.approx(12.5, abs=1e-4)


def test_partly_in_range_vehicle_reports_its_near_face_and_beyond_range_reports_range(make_world):
    assert sensor(beams=8, range_m=60.0).observe(make_world([[0, 0], [62, 0]]))[0] == pytest.approx(59.5)
    assert sensor(beams=8, range_m=60.0).observe(make_world([[0, 0], [63, 0]]))[0] == 60.0


def test_ego_inside_another_vehicle_reads_zero(make_world):
    assert sensor(beams=8).observe(make_world([[0, 0], [1, 0.5]])).tolist() == [0.0] * 8


def test_ray_box_distances_is_all_beams_by_all_boxes():
    d = ray_box_distances(
        np.zeros(2),
        beam_angles(0.0, 4),
        np.array([[10.0, 0.0], [0.0, -10.0]]),
        np.array([0.0, 0.3]),
        np.array([[1.0, 1.0], [2.0, 1.0]]),
    )
    assert d.shape == (4, 2)
    assert d[0, 0] == pytest.approx(9.0)
    assert np.isinf(d[0, 1]) and np.isinf(d[1, 0]) and np.isinf(d[2, 0])
    assert 8.0 < d[3, 1] < 9.0


def test_range_noise_has_the_configured_sigma(make_world):
    # A 400 m long vehicle turned sideways 20 m ahead is a wall: every beam within 45 degrees
    # of the heading hits it at a known range well inside (0, range_m), so nothing clips.
    wall = make_world([[0, 0], [20, 0]], headings=[0.0, math.pi / 2], lengths=[5, 400])
    truth = sensor(beams=400).observe(wall)[:, None]
    s = LidarSensor(LidarSensorConfig(beams=400, range_noise_m=0.3))
    s.reset(np.random.default_rng(5))
    errors = np.stack([s.observe(wall) for _ in range(200)], axis=1) - truth
    ahead = np.r_[0:50, 351:400]
    assert truth[ahead].max() < 27.0
    noise = errors[ahead].ravel()
    assert noise.size >= 19800
    assert np.std(noise) == pytest.approx(0.3, rel=0.03)
    assert abs(np.mean(noise)) < 4 * 0.3 / math.sqrt(noise.size)


def test_noisy_ranges_are_clipped_to_zero_and_range(make_world):
    s = LidarSensor(LidarSensorConfig(beams=400, range_m=60.0, range_noise_m=0.3))
    s.reset(np.random.default_rng(6))
    empty = np.stack([s.observe(make_world([[0, 0]])) for _ in range(20)])
    inside = np.stack([s.observe(make_world([[0, 0], [1, 0]])) for _ in range(20)])
    assert empty.max() == 60.0 and np.mean(empty == 60.0) == pytest.approx(0.5, abs=0.03)
    assert inside.min() == 0.0 and np.mean(inside == 0.0) == pytest.approx(0.5, abs=0.03)


def test_same_seed_same_readings_different_seed_different(make_world):
    def readings(seed):
        s = LidarSensor(LidarSensorConfig(beams=16))
        s.reset(np.random.default_rng(seed))
        return np.stack([s.observe(make_world([[0, 0], [20 + t, 2]], step=t)) for t in range(5)])

    np.testing.assert_array_equal(readings(1), readings(1))
    assert not np.array_equal(readings(1), readings(2))
