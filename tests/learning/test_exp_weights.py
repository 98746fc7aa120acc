"""Exponential-weights DAgger: Hedge's update on synthetic losses, and a tiny run on real highway-env."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from drive_il.config import Gate
from drive_il.evaluation.run_report import write_report
from drive_il.learning.exp_weights import (
    best_iterate,
    bootstrap_weights,
    hedge_rate,
    hedge_update,
    probabilities,
    run_exp_weights,
)
from drive_il.policies.registry import policy_factory
from drive_il.rollout.collection import record_episodes

from .conftest import tiny_highway


def test_rate_is_the_regret_bound_minimiser():
    assert hedge_rate(k=4, rounds=8) == pytest.approx(math.sqrt(8 * math.log(4) / 8))


def test_hedge_update_is_multiplicative():
    log_w = np.log(np.full(3, 1 / 3))
    out = probabilities(hedge_update(log_w, np.array([0.0, 1.0, 0.5]), eta=2.0))
    expected = np.array([1.0, math.exp(-2.0), math.exp(-1.0)])
    np.testing.assert_allclose(out, expected / expected.sum())


def test_hedge_concentrates_on_the_member_with_the_smallest_loss():
    rng = np.random.default_rng(0)
    log_w, means = np.log(np.full(4, 0.25)), np.array([0.5, 0.2, 0.6, 0.4])
    for _ in range(400):
        log_w = hedge_update(log_w, (rng.random(4) < means).astype(float), eta=hedge_rate(k=4, rounds=400))
    assert int(np.argmax(probabilities(log_w))) == 1


def test_best_iterate_and_bootstrap_weights():
    assert best_iterate([0.3, 0.1, 0.2]) == 1
    episode = np.repeat(np.arange(5), 3)
    w = bootstrap_weights(episode, np.random.default_rng(1))
    assert w.sum() == 15 and all(len(set(w[episode == e])) == 1 for e in range(5))


def test_a_tiny_run_reports_weights_losses_and_the_chosen_policy(tmp_path):
    scenario = tiny_highway(
        duration_s=5,
        dagger={"rounds": 3, "episodes_per_round": 1, "gate": Gate.NONE},
        exp_weights={"pool_size": 2},
    )
    (chunk,) = record_episodes(scenario, policy_factory("expert"), [0, 1, 2], tmp_path / "d.mcap")
    summary = run_exp_weights(scenario, out_dir=tmp_path / "run", demos=[chunk.path])
    assert json.loads((tmp_path / "run" / "exp_weights.json").read_text()) == summary
    assert [h["round"] for h in summary["history"]] == [1, 2, 3]
    for h in summary["history"]:
        assert sum(h["weights"]) == pytest.approx(1.0) and len(h["losses"]) == 2 and h["states"] > 0
    assert summary["eta"] == pytest.approx(hedge_rate(k=2, rounds=3))
    assert summary["sqrt_log_k_over_t"] == pytest.approx(math.sqrt(math.log(2) / 3))
    assert (tmp_path / "run" / "policy_chosen" / "weights.safetensors").is_file()
    own = [h["own_loss"] for h in summary["history"]]
    assert summary["chosen"]["own_loss"] == min(own)
    paths = write_report(tmp_path / "run")  # `drive-il report` on the exp-weights folder
    md = paths.summary_md.read_text()
    assert "## Exponential weights (exp_weights.json)" in md and summary["chosen"]["folder"] in md
    assert f"average regret {summary['average_regret']:+.3f}" in md
    assert json.loads(paths.metrics_json.read_text())["experiments"]["exp_weights"]["k"] == 2
