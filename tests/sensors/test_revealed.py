from __future__ import annotations

from dataclasses import replace

import numpy as np

from drive_il.config import KinematicsSensorConfig
from drive_il.sensors.revealed import OneFrameTracker, Reveal, reveal

NOTHING_HIDDEN = Reveal(noise=False, dropout=False, nearest=False, hide_intentions=False, track=False)


def _with_intentions(world):
    """``world`` whose other cars have target lanes, target speeds and IDM parameters (the ego none)."""
    v = world.vehicles
    n = len(v)
    idm = replace(
        v.idm,
        desired_speed_mps=np.r_[np.nan, np.linspace(24.0, 28.0, n - 1)],
        time_headway_s=np.r_[np.nan, np.linspace(1.0, 2.0, n - 1)],
    )
    return replace(
        world,
        vehicles=replace(
            v,
            target_lane_id=np.r_[0, np.ones(n - 1)].astype(np.int32),
            target_speed_mps=np.r_[25.0, np.full(n - 1, 27.0)],
            idm=idm,
        ),
    )


def _world(make_world):
    # the ego at 0; cars at 10, -20, 30, 45, 70 and 200 m: 70 and 200 out of a 60 m range
    return _with_intentions(
        make_world([[0, 0], [30, 0], [-20, 0], [10, 0], [45, 0], [70, 0], [200, 0]], speeds=[25] * 7)
    )


def test_nothing_hidden_gives_back_every_car_as_it_is_nearest_first(make_world):
    world = _world(make_world)
    seen = reveal(world, KinematicsSensorConfig(), np.random.default_rng(0), what=NOTHING_HIDDEN)
    assert seen.vehicles.id.tolist() == [0, 3, 2, 1, 4, 5, 6]
    rows = seen.vehicles.id
    for name, value in world.vehicles.arrays().items():
        assert np.array_equal(seen.vehicles.arrays()[name], value[rows], equal_nan=True), name


def test_the_students_view_keeps_its_k_nearest_in_range_noisy_and_without_intentions(make_world):
    world = _world(make_world)
    sensor = KinematicsSensorConfig(vehicles=3, range_m=60, dropout=0.0)
    seen = reveal(world, sensor, np.random.default_rng(1))
    v = seen.vehicles
    assert v.id.tolist() == [0, 3, 2, 1]  # 10, 20 and 30 m away; 45 m is the fourth nearest
    assert v.position_m[0].tolist() == [0.0, 0.0] and v.speed_mps[0] == 25.0  # the ego's odometry is exact
    assert v.target_lane_id[0] == 0 and v.target_speed_mps[0] == 25.0  # and its own plan is known
    error = v.position_m[1:] - world.vehicles.position_m[v.id[1:]]
    assert 0 < np.abs(error).max() < 5 * sensor.position_noise_m
    assert np.allclose(v.lane_longitudinal_m - v.position_m[:, 0], 0.0)  # lane coordinates moved with it
    assert 0 < np.abs(v.speed_mps[1:] - 25.0).max() < 5 * sensor.velocity_noise_mps
    assert (v.target_lane_id[1:] == v.lane_id[1:]).all() and np.isnan(v.target_speed_mps[1:]).all()
    assert np.array_equal(v.idm.desired_speed_mps[1:], v.speed_mps[1:])  # taken to want what they drive
    assert np.allclose(v.idm.time_headway_s[1:], 1.5)  # the mean of the world's six others: a prior


def test_a_crashed_car_is_not_reported_as_crashed(make_world):
    world = _world(make_world)
    world = replace(world, vehicles=replace(world.vehicles, crashed=np.array([False, True, *[False] * 5])))
    seen = reveal(world, KinematicsSensorConfig(dropout=0.0), np.random.default_rng(0))
    assert 1 in seen.vehicles.id and not seen.vehicles.crashed.any()


def test_noise_is_along_and_across_each_cars_lane(make_world):
    world = _world(make_world)  # every lane heading north: along the lane is world y
    north = replace(world, vehicles=replace(world.vehicles, lane_heading_rad=np.full(7, np.pi / 2)))
    sensor = KinematicsSensorConfig(dropout=0.0, velocity_noise_mps=0.0)
    seen = reveal(north, sensor, np.random.default_rng(2))
    moved = seen.vehicles.position_m - north.vehicles.position_m[seen.vehicles.id]
    along = seen.vehicles.lane_longitudinal_m - north.vehicles.lane_longitudinal_m[seen.vehicles.id]
    across = seen.vehicles.lateral_offset_m - north.vehicles.lateral_offset_m[seen.vehicles.id]
    assert np.allclose(moved[:, 1], along) and np.allclose(moved[:, 0], -across)


def test_dropout_misses_cars_and_frees_their_rows(make_world):
    world = _world(make_world)
    always = KinematicsSensorConfig(vehicles=3, dropout=0.999999)
    assert reveal(world, always, np.random.default_rng(0)).vehicles.id.tolist() == [0]
    draws = [
        reveal(world, KinematicsSensorConfig(vehicles=3, dropout=0.5), np.random.default_rng(s))
        for s in range(40)
    ]
    reported = {tuple(d.vehicles.id.tolist()) for d in draws}
    assert len(reported) > 3 and any(4 in r for r in reported)  # the 45 m car takes a missed car's row


def test_lifting_one_limit_keeps_the_others_draws(make_world):
    world = _world(make_world)
    sensor = KinematicsSensorConfig(vehicles=3, dropout=0.3)
    with_noise = reveal(world, sensor, np.random.default_rng(7))
    exact = reveal(world, sensor, np.random.default_rng(7), what=Reveal(noise=False))
    assert with_noise.vehicles.id.tolist() == exact.vehicles.id.tolist()  # the same cars missed
    assert np.array_equal(exact.vehicles.position_m, world.vehicles.position_m[exact.vehicles.id])


def test_lifting_the_nearest_limit_keeps_each_cars_noise_and_the_next_decisions_draws(make_world):
    world = _world(make_world)
    sensor = KinematicsSensorConfig(vehicles=3, dropout=0.3)
    near, every = np.random.default_rng(3), np.random.default_rng(3)
    for _ in range(3):  # a stream that drifted would miss other cars at the next decision
        a, b = reveal(world, sensor, near), reveal(world, sensor, every, what=Reveal(nearest=False))
        assert b.vehicles.id[: len(a.vehicles)].tolist() == a.vehicles.id.tolist()
        assert np.array_equal(b.vehicles.position_m[: len(a.vehicles)], a.vehicles.position_m)


def test_the_tracker_coasts_a_car_missed_once_and_drops_it_when_missed_twice(make_world):
    tracker = OneFrameTracker(decision_dt_s=1.0)
    sensor = KinematicsSensorConfig(vehicles=3, position_noise_m=0.0, velocity_noise_mps=0.0, dropout=0.0)
    first = reveal(_world(make_world), sensor, np.random.default_rng(0))
    assert tracker.update(first) is first
    lost = replace(first, vehicles=first.vehicles.take(np.array([0, 1, 3])))  # car 2 (at -20 m) missed
    coasted = tracker.update(lost)
    assert coasted.vehicles.id.tolist() == [0, 3, 1, 2]
    assert coasted.vehicles.position_m[-1].tolist() == [-20.0 + 25.0, 0.0]  # moved on 1 s at 25 m/s
    assert coasted.vehicles.lane_longitudinal_m[-1] == 5.0
    again = tracker.update(lost)  # the last frame lacked it too: lost
    assert again.vehicles.id.tolist() == [0, 3, 1]
    tracker.reset()
    assert tracker.update(lost) is lost
