"""Paired statistics on synthetic data with known answers: McNemar, Wilson, paired bootstrap, Poisson."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drive_il.evaluation.metrics import mcnemar_exact_p, wilson_interval
from drive_il.evaluation.paired import (
    MCNEMAR,
    PAIRED_BOOTSTRAP,
    compare_collisions,
    compare_means,
    compare_pooled,
    paired_bootstrap,
    poisson_interval,
)


def test_mcnemar_exact_p_of_7_against_18_discordant_pairs():
    # 2 * P(X <= 7) for X ~ Bin(25, 1/2) = 2 * 21607936 / 2**25
    assert mcnemar_exact_p(7, 18) == pytest.approx(0.0433, abs=5e-5)
    assert mcnemar_exact_p(7, 18) == pytest.approx(2 * sum(math.comb(25, k) for k in range(8)) / 2**25)


def test_wilson_of_0_in_50_and_0_in_200():
    assert wilson_interval(0, 50) == (0.0, pytest.approx(0.0713, abs=1e-4))  # [0, 7.13%]
    assert wilson_interval(0, 200)[1] == pytest.approx(0.0188, abs=5e-4)


def test_compare_collisions_counts_discordant_seeds_and_gives_wilson_sides():
    a = {s: s < 7 for s in range(100)}  # seeds 0..6 collide for a only
    b = {s: 50 <= s < 68 for s in range(100)}  # 18 seeds for b only
    c = compare_collisions("a", "b", a | {999: True}, b)  # a seed only a drove is not paired
    assert (c.test, c.n, c.only_a, c.only_b) == (MCNEMAR, 100, 7, 18)
    assert c.p_value == pytest.approx(mcnemar_exact_p(7, 18))
    assert c.significant and c.value_a == 0.07 and c.value_b == 0.18
    assert c.ci95_a == wilson_interval(7, 100) and c.ci95_b == wilson_interval(18, 100)


def test_pooled_pairs_each_network_with_the_other_setting_s_of_the_same_seed():
    a = {0: {1: True, 2: False, 3: True}, 1: {1: False, 2: True}, 7: {1: True}}  # network 7: a only
    b = {0: {1: False, 2: False, 3: True}, 1: {1: True, 2: True, 9: True}}  # episode 9: b only
    c = compare_pooled("a", "b", a, b)
    assert (c.n, c.only_a, c.only_b) == (5, 1, 1), "(0,1) only a, (1,1) only b; (0,3), (1,2) both"
    assert c.value_a == pytest.approx(3 / 5) and c.value_b == pytest.approx(3 / 5)


def test_paired_bootstrap_sees_a_shift_that_unpaired_intervals_hide():
    """Seeds differ a lot (traffic), policies by 0.3 m/s on every seed: only the pairing shows it."""
    rng = np.random.default_rng(3)
    per_seed = rng.normal(23.0, 3.0, size=200)
    a, b = per_seed + 0.3 + rng.normal(0, 0.2, 200), per_seed + rng.normal(0, 0.2, 200)
    d = paired_bootstrap(a, b, rng=np.random.default_rng(0))
    assert d.n == 200 and d.difference == pytest.approx(float((a - b).mean()))
    assert d.ci95[0] > 0.2 and d.ci95[1] < 0.4 and d.p_value < 0.01
    half = 1.96 * 3.0 / math.sqrt(200)  # each mean's own interval is far wider than the shift
    assert half > 0.3


def test_paired_bootstrap_of_equal_policies_is_not_significant_and_reproducible():
    x = np.random.default_rng(1).normal(size=100)
    y = x[::-1].copy()  # the same values paired differently: mean difference exactly 0
    first = paired_bootstrap(x, y, rng=np.random.default_rng(0))
    assert first.difference == pytest.approx(0.0, abs=1e-12) and first.p_value > 0.5
    assert first == paired_bootstrap(x, y, rng=np.random.default_rng(0))


def test_paired_bootstrap_drops_pairs_with_a_missing_side_and_refuses_unequal_lengths():
    d = paired_bootstrap(
        np.array([1.0, np.nan, 3.0]), np.array([0.0, 1.0, np.nan]), rng=np.random.default_rng(0)
    )
    assert d.n == 1 and d.difference == 1.0 and d.ci95 == (1.0, 1.0)
    assert paired_bootstrap(np.array([np.nan]), np.array([1.0]), rng=np.random.default_rng(0)).n == 0
    with pytest.raises(ValueError, match="differ in length"):
        paired_bootstrap(np.zeros(2), np.zeros(3), rng=np.random.default_rng(0))


def test_compare_means_pairs_by_seed_not_by_position():
    a = {1: 10.0, 2: 20.0, 3: 30.0}
    b = {3: 29.0, 1: 9.0, 2: 19.0, 4: 0.0}
    c = compare_means("a", "b", "mean_speed_mps", a, b, rng=np.random.default_rng(0))
    assert (c.test, c.n, c.difference, c.ci95) == (PAIRED_BOOTSTRAP, 3, pytest.approx(1.0), (1.0, 1.0))
    assert c.p_value == pytest.approx(2 / 2001)


def test_poisson_interval_matches_the_exact_bounds():
    assert poisson_interval(0, 1.0) == (0.0, pytest.approx(-math.log(0.025), rel=1e-6))  # 3.689
    low, high = poisson_interval(1, 2.0)
    assert low == pytest.approx(-math.log(0.975) / 2, rel=1e-6) and high == pytest.approx(
        5.5716 / 2, rel=1e-4
    )
    low, high = poisson_interval(10, 10.0)
    assert low == pytest.approx(0.4795, rel=1e-3) and high == pytest.approx(1.8390, rel=1e-3)
    assert all(math.isnan(v) for v in poisson_interval(3, 0.0))
