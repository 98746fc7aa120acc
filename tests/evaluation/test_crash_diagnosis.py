"""benchmarks/crash_diagnosis.py: which missed cars a tracked student's tracker still had."""

from types import SimpleNamespace

import numpy as np
import pytest

from drive_il.config import FeatureMap


@pytest.fixture(scope="module")
def diagnosis(benchmark_script):
    with benchmark_script("crash_diagnosis") as module:
        yield module


def frame(*cars: tuple[float, float, float]) -> np.ndarray:
    """A (1+5, 5) object list: the ego (1 lane left of 3), then (dx, dy, dvx) cars."""
    out = np.zeros((6, 5), np.float32)
    out[0] = [1, 25.0, 0.0, 0.0, 1]
    for i, (dx, dy, dvx) in enumerate(cars, start=1):
        out[i] = [1, dx, dy, dvx, 0.0]
    return out


def test_a_car_no_row_reports_within_3_m_is_unreported(diagnosis):
    cars = np.array([[10.0, 0.0], [-5.0, 4.0]])
    assert diagnosis.unreported(cars, frame((11.0, 0.5, 0.0))).tolist() == [False, True]
    assert diagnosis.unreported(cars, frame()).tolist() == [True, True]


def test_the_tracker_coasts_a_car_missed_once_and_loses_it_the_second_time(diagnosis):
    student = SimpleNamespace(feature_map=FeatureMap.TRACKED_LANE_SLOTS)
    watched = diagnosis.Watched(student, expert=None)
    truth = np.array([[15.0, 4.0]])
    assert watched.coasted(frame((20.0, 4.0, -5.0)), truth) == (False,), "the first frame: seen, 5 m away"
    assert watched.coasted(frame(), truth) == (True,), "missed: coasted 1 s at -5 m/s, onto the car"
    assert watched.coasted(frame(), truth - [5.0, 0.0]) == (False,), "missed again: one frame of coasting"
    held = diagnosis.Watched(SimpleNamespace(feature_map=FeatureMap.HELD_LANE_SLOTS), expert=None)
    assert held.coasted(frame(), truth) is None


def test_a_decision_line_gives_the_expert_s_costs_beside_its_collision_flags(diagnosis):
    from drive_il.sim.actions import MetaAction

    step = diagnosis.Step(
        MetaAction.SLOWER, MetaAction.IDLE, np.array([0.9, 0.2, 1.0, 1.0, 0.1]), (True, True, True, True, True),
        (41.25, 12.5, 60.0, 55.0, 30.0), 0.3, np.zeros((0, 3)), None,
    )  # fmt: skip
    line = diagnosis.step_line(step, 2)
    assert line.startswith("  t-2: student SLOWER     expert IDLE       collision p [0.9 0.2 1.  1.  0.1]")
    assert (
        "expert's best plan collides [1 1 1 1 1] costs [41.2 12.5 60.0 55.0 30.0] offset +0.3 m; ego nan m/s, none ahead"
        in line
    )


def _step(diagnosis, *, speed: float, leader, collides=(False,) * 5, missed=0):
    from drive_il.sim.actions import MetaAction

    return diagnosis.Step(
        MetaAction.IDLE, MetaAction.IDLE, np.zeros(5), tuple(collides), (0.0,) * 5, 0.0,
        np.zeros((missed, 3)), None, speed, leader,
    )  # fmt: skip


def test_the_leader_is_the_nearest_car_ahead_in_the_ego_s_lane(diagnosis):
    dx = np.array([12.0, 5.0, -3.0, 30.0])
    lanes = np.array([2, 1, 2, 2])
    speeds = np.array([18.5, 25.0, 21.0, 19.0])
    assert diagnosis.leader_in_lane(dx, lanes, speeds, ego_lane=2) == (12.0, 18.5)
    assert diagnosis.leader_in_lane(dx, lanes, speeds, ego_lane=0) is None
    assert diagnosis.leader_in_lane(dx[2:3], lanes[2:3], speeds[2:3], ego_lane=2) is None, "behind only"


def test_a_crash_after_five_decisions_at_the_lowest_speed_behind_a_slower_leader_is_boxed(diagnosis):
    boxed = [_step(diagnosis, speed=20.0, leader=(9.0 - k, 18.5)) for k in range(5)]
    assert diagnosis.boxed_run(boxed, 20.0) == 5
    assert diagnosis.crash_kind(boxed, 20.0) is diagnosis.CrashKind.BOXED
    assert diagnosis.crash_kind(boxed, None) is diagnosis.CrashKind.OTHER, "no lowest target speed: not boxed"
    faster_leader = [*boxed[:4], _step(diagnosis, speed=20.0, leader=(5.0, 20.5))]
    assert diagnosis.boxed_run(faster_leader, 20.0) == 0, "the run counts back from the last decision"
    above = [_step(diagnosis, speed=21.0, leader=(9.0, 18.5)), *boxed[1:]]
    assert diagnosis.boxed_run(above, 20.0) == 4
    assert diagnosis.crash_kind(above, 20.0) is diagnosis.CrashKind.OTHER


def test_a_crash_that_is_not_boxed_is_hemmed_then_a_missed_car_then_other(diagnosis):
    hemmed = [_step(diagnosis, speed=25.0, leader=None, collides=(True,) * 5, missed=1)]
    missed = [_step(diagnosis, speed=25.0, leader=None, collides=(True, False, True, True, True), missed=1)]
    assert diagnosis.crash_kind(hemmed, 20.0) is diagnosis.CrashKind.HEMMED
    assert diagnosis.crash_kind(missed, 20.0) is diagnosis.CrashKind.MISSED_CAR
    assert (
        diagnosis.crash_kind([_step(diagnosis, speed=25.0, leader=(4.0, 20.0))], 20.0)
        is diagnosis.CrashKind.OTHER
    )


def test_seeds_are_comma_separated_non_negative_integers(diagnosis):
    import argparse

    assert diagnosis.seed_list("200003,200012") == [200003, 200012]
    for bad in ("200003,x", "-1", ""):
        with pytest.raises(argparse.ArgumentTypeError):
            diagnosis.seed_list(bad)
