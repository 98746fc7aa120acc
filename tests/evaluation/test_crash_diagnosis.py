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
    assert "expert's best plan collides [1 1 1 1 1] costs [41.2 12.5 60.0 55.0 30.0] offset +0.3 m" in line
