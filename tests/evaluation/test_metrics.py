"""Metrics are pure functions: checked here on synthetic arrays with known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drive_il.errors import BackendError
from drive_il.evaluation.metrics import (
    lane_changes,
    lane_changes_per_min,
    mean_abs_jerk_mps3,
    mean_ci95,
    path_length_m,
    summarize,
    wilson_interval,
)
from drive_il.evaluation.records import EpisodeRecord, Outcome, failed_at_reset


def record(speeds, *, outcome=Outcome.TIME_LIMIT, dt=1.0, policy="p", offroad=None, decision_ms=None):
    speeds = np.asarray(speeds, float)
    t = len(speeds) - 1
    x = np.concatenate([[0.0], np.cumsum(speeds[1:] * dt)])
    return EpisodeRecord(
        scenario="s",
        policy=policy,
        seed=0,
        decision_dt_s=dt,
        outcome=outcome,
        time_s=np.arange(t + 1) * dt,
        position_m=np.stack([x, np.zeros_like(x)], 1),
        speed_mps=speeds,
        lane_segment=np.zeros(t + 1, np.int32),
        lane_index=np.zeros(t + 1, np.int32),
        ttc_s=np.full(t + 1, 10.0),
        offroad=np.zeros(t + 1, bool) if offroad is None else np.asarray(offroad),
        gap_ahead_m=np.full(t + 1, np.inf),
        lane_offset=np.zeros(t + 1),
        reward=np.ones(t),
        decision_ms=np.full(t, 2.0) if decision_ms is None else np.asarray(decision_ms, float),
    )


def test_path_length():
    assert path_length_m(np.array([[0, 0], [3, 4], [3, 10]], float)) == pytest.approx(11.0)
    assert path_length_m(np.zeros((1, 2))) == 0.0


def test_jerk_of_constant_acceleration_is_zero_and_of_a_kink_is_known():
    assert mean_abs_jerk_mps3(np.array([0.0, 1, 2, 3, 4]), 0.5) == pytest.approx(0.0)
    # speeds 0,0,1 at dt=1: accelerations 0,1 -> one jerk of 1 m/s^3
    assert mean_abs_jerk_mps3(np.array([0.0, 0.0, 1.0]), 1.0) == pytest.approx(1.0)
    assert math.isnan(mean_abs_jerk_mps3(np.array([1.0, 2.0]), 1.0))


def test_lane_changes_ignore_segment_transitions():
    segment = np.array([0, 0, 0, 1, 1, 1])
    index = np.array([1, 0, 0, 2, 1, 1])
    assert lane_changes(segment, index) == 2, "0->0 index change counted, segment hop 0->1 not"
    assert lane_changes_per_min(segment, index, 30.0) == pytest.approx(4.0)


def test_wilson_interval():
    low, high = wilson_interval(0, 100)
    assert low == 0.0 and 0.03 < high < 0.04
    low, high = wilson_interval(50, 100)
    assert low < 0.5 < high and high - low == pytest.approx(0.19, abs=0.01)


def test_mean_ci95():
    mean, half = mean_ci95([1.0, 2.0, 3.0])
    assert mean == 2.0 and half == pytest.approx(1.96 / math.sqrt(3))


def test_summarize():
    records = [
        record([20, 20, 20], outcome=Outcome.COLLISION, offroad=[False, True, False]),
        record([30, 30, 30], decision_ms=[1.0, 100.0]),
    ]
    s = summarize(records)
    assert s.episodes == 2 and s.steps == 4
    assert s.collision_rate == 0.5 and s.offroad_rate == 0.5
    assert s.mean_speed_mps == 25.0
    assert s.progress_m == pytest.approx(50.0)
    assert s.mean_return == 2.0
    assert s.decision_ms_mean == pytest.approx((2 + 2 + 1 + 100) / 4)
    assert s.decision_ms_p95 > 50


def test_native_decisions_are_reported_as_missing():
    s = summarize([record([20, 21, 22], decision_ms=[math.nan, math.nan])])
    assert math.isnan(s.decision_ms_mean)
    assert s.to_json()["decision_ms_mean"] is None


def test_record_shapes_are_validated():
    with pytest.raises(ValueError, match="expected 6 rows, got 3"):
        EpisodeRecord(**{**record([1, 2, 3]).__dict__, "reward": np.ones(5)})


def test_exact_mcnemar_matches_the_binomial_tail():
    from drive_il.evaluation.metrics import mcnemar_exact_p

    assert mcnemar_exact_p(5, 0) == pytest.approx(0.0625)
    assert mcnemar_exact_p(0, 5) == pytest.approx(0.0625)
    assert mcnemar_exact_p(3, 3) == 1.0
    assert mcnemar_exact_p(0, 0) == 1.0
    assert mcnemar_exact_p(10, 1) == pytest.approx(2 * (1 + 11) / 2**11)
    with pytest.raises(ValueError):
        mcnemar_exact_p(-1, 2)


def test_paired_collisions_count_only_shared_seeds():
    from drive_il.evaluation.metrics import paired_collisions

    a = {1: True, 2: False, 3: True, 4: False, 9: True}
    b = {1: True, 2: True, 3: False, 4: False, 7: True}
    p = paired_collisions(a, b)
    assert (p.n, p.only_a, p.only_b) == (4, 1, 1) and p.p_value == 1.0


def test_error_episodes_are_counted_apart_and_left_out_of_every_rate():
    crash = record([10.0, 10.0], outcome=Outcome.COLLISION)
    calm = record([20.0, 20.0, 20.0])
    errors = [
        record([0.0, 0.0], outcome=Outcome.ERROR),
        failed_at_reset("s", "p", 9, 1.0, BackendError("no gap")),
    ]
    s = summarize([crash, calm, *errors])
    assert (s.episodes, s.errors) == (4, 2) and s.error_rate == pytest.approx(0.5)
    assert s.collision_rate == pytest.approx(0.5), "1 collision in the 2 driven episodes, not 1 in 4"
    assert s.mean_speed_mps == pytest.approx(15.0) and s.offroad_rate == 0.0
    assert s.decision_ms_mean == pytest.approx(2.0)
    only_errors = summarize(errors)
    assert only_errors.errors == 2 and math.isnan(only_errors.collision_rate), "no driving: no rate, not 0%"
    assert math.isnan(only_errors.mean_speed_mps) and math.isnan(only_errors.min_ttc_s)
