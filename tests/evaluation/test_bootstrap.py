"""Bootstrap statistics on synthetic arrays with known answers."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from drive_il.evaluation.bootstrap import (
    bootstrap_ci,
    episode_ci95,
    intervals_overlap,
    nan_to_none,
    safe_ratio,
)


def _rng(seed: int = 0) -> np.random.Generator:
    return np.random.default_rng(seed)


def test_contains_sample_mean():
    x = _rng(1).normal(5.0, 2.0, size=200)
    lo, hi = bootstrap_ci(x, rng=_rng())
    assert lo < x.mean() < hi


def test_shrinks_with_more_data():
    data = _rng(2).normal(0.0, 1.0, size=2000)
    small = bootstrap_ci(data[:50], rng=_rng())
    large = bootstrap_ci(data, rng=_rng())
    assert large[1] - large[0] < 0.5 * (small[1] - small[0])


def test_width_matches_normal_theory():
    """For the mean of 400 unit-variance draws the 95% interval is about 2 * 1.96 / 20 wide."""
    x = _rng(3).normal(0.0, 1.0, size=400)
    lo, hi = bootstrap_ci(x, rng=_rng(), resamples=4000)
    expected = 2 * 1.96 * x.std(ddof=1) / math.sqrt(x.size)
    assert hi - lo == pytest.approx(expected, rel=0.1)


def test_deterministic_given_rng():
    x = _rng(4).exponential(size=30)
    assert bootstrap_ci(x, rng=_rng(7)) == bootstrap_ci(x, rng=_rng(7))
    assert bootstrap_ci(x, rng=_rng(7)) != bootstrap_ci(x, rng=_rng(8))


def test_empty_and_all_nan_give_nan():
    for values in (np.array([]), np.array([math.nan, math.nan])):
        lo, hi = bootstrap_ci(values, rng=_rng())
        assert math.isnan(lo) and math.isnan(hi)


def test_nan_values_are_dropped():
    x = _rng(5).normal(size=40)
    with_nan = np.concatenate([x, [math.nan, math.inf]])
    assert bootstrap_ci(with_nan, rng=_rng()) == bootstrap_ci(x, rng=_rng())


def test_single_value_and_constant_data():
    assert bootstrap_ci(np.array([3.0]), rng=_rng()) == (3.0, 3.0)
    assert bootstrap_ci(np.full(10, 0.0), rng=_rng()) == (0.0, 0.0)


def test_statistics_with_and_without_axis():
    x = _rng(6).normal(size=60)
    lo, hi = bootstrap_ci(x, np.median, rng=_rng())
    assert lo <= np.median(x) <= hi
    p90 = bootstrap_ci(x, lambda v: float(np.percentile(v, 90)), rng=_rng(), resamples=300)  # no axis=
    assert p90[0] <= np.percentile(x, 90) <= p90[1]


def test_level_and_resamples_are_checked():
    with pytest.raises(ValueError, match="level"):
        bootstrap_ci(np.ones(3), rng=_rng(), level=1.0)
    with pytest.raises(ValueError, match="resamples"):
        bootstrap_ci(np.ones(3), rng=_rng(), resamples=0)
    narrow, wide = (bootstrap_ci(np.arange(50.0), rng=_rng(), level=lv) for lv in (0.5, 0.99))
    assert wide[0] < narrow[0] < narrow[1] < wide[1]


def test_episode_ci95_reads_episode_fields():
    episodes = [
        {"collided": i < 2, "mean_speed_mps": 20.0 + i, "progress_m": 100.0, "return": 1.0, "min_ttc_s": None}
        for i in range(10)
    ]
    ci = episode_ci95(episodes, rng=_rng())
    assert set(ci) == {"collision_rate", "mean_speed_mps", "progress_m", "mean_return", "min_ttc_s"}
    assert ci["collision_rate"][0] <= 0.2 <= ci["collision_rate"][1]
    assert ci["progress_m"] == (100.0, 100.0)
    assert all(math.isnan(v) for v in ci["min_ttc_s"])  # every value null: no interval, not a crash


def test_safe_ratio_and_overlap():
    assert safe_ratio(3.0, 2.0) == 1.5
    assert all(math.isnan(safe_ratio(a, b)) for a, b in ((1.0, 0.0), (None, 1.0), (1.0, math.nan)))
    assert intervals_overlap((0.0, 1.0), (0.5, 2.0)) is True
    assert intervals_overlap((0.0, 1.0), (1.5, 2.0)) is False
    assert intervals_overlap((0.0, math.nan), (0.0, 1.0)) is None


def test_nan_to_none_makes_strict_json():
    doc = nan_to_none({"a": math.nan, "b": [1.0, (math.inf, 2)], "c": {"d": -math.inf, "e": "x"}})
    assert doc == {"a": None, "b": [1.0, [None, 2]], "c": {"d": None, "e": "x"}}
    json.dumps(doc, allow_nan=False)
