"""Horizon experiment: exponent fit on synthetic power laws, horizon override, and a tiny real run."""

from __future__ import annotations

import json

import numpy as np
import pytest

from drive_il.cli.main import main
from drive_il.errors import ConfigError
from drive_il.evaluation.run_report import write_report
from drive_il.experiments.horizon import (
    horizon_budget,
    horizon_plan,
    run_horizon,
    with_horizon,
)
from drive_il.experiments.horizon_fit import bootstrap_exponent, fit_exponent
from drive_il.scenarios import load_scenario

EVAL = load_scenario("highway").seeds.eval.start
"""The shipped highway scenario's first evaluation seed (it moves with every final measurement)."""


def test_fit_recovers_a_power_law():
    h = np.array([10, 20, 40, 80])
    k, log_c = fit_exponent(h, 0.3 * h**2.0)
    assert k == pytest.approx(2.0) and np.exp(log_c) == pytest.approx(0.3)
    assert fit_exponent(h, [-1, -1, 0, 1]) is None


def test_bootstrap_interval_covers_the_true_exponent():
    rng = np.random.default_rng(0)
    h = [10, 20, 40, 80]
    students = [rng.normal(0.05 * x**1.5, 0.5, size=60) for x in h]
    experts = [rng.normal(0.0, 0.5, size=60) for _ in h]
    fit = bootstrap_exponent(h, students, experts, rng=rng, replicates=300)
    low, high = fit["exponent_ci95"]
    assert low < 1.5 < high and len(fit["gap_ci95"]) == 4


def test_with_horizon_is_a_validated_copy():
    s = load_scenario("highway")
    h = with_horizon(s, 12)
    assert h.road.decisions_per_episode == 12 and s.road.duration_s == 30


def test_bad_horizons_are_one_line_errors(tmp_path, capsys):
    for horizons in ("10,x", "10"):
        assert main(["experiment", "horizon", "highway", "--horizons", horizons, "--out", str(tmp_path)]) == 2
        assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_a_tiny_horizon_run(tmp_path):
    s = load_scenario("highway")
    scenario = s.model_copy(update={"student": s.student.model_copy(update={"epochs": 2, "hidden": (8,)})})
    result = run_horizon(
        scenario, horizons=[3, 6], out_dir=tmp_path, labels=12, rounds=1, eval_episodes=2,
        advantage_episodes=1, advantage_every_steps=2, advantage_rollout_steps=2,
    )  # fmt: skip
    assert [r["H"] for r in result["per_horizon"]] == [3, 6]
    assert set(result["fits"]) == {"bc", "dagger"}
    assert json.loads((tmp_path / "horizon.json").read_text())["label_budget"] == 12
    assert (tmp_path / "horizon.png").stat().st_size > 0
    assert result["per_horizon"][0]["advantage"]["states"] >= 1
    page = write_report(tmp_path).html.read_text()  # `drive-il report` on the experiment folder
    assert "Gap against the horizon (horizon.json)" in page and "collisions bc [95% Wilson] of 2" in page
    assert page.count("data:image/png;base64,") == 1  # horizon.png, embedded


def test_the_budget_and_seed_plan_at_one_horizon():
    assert horizon_budget(400, 10, 2) == (40, 10, 20)
    with pytest.raises(ConfigError, match="do not cover demonstrations and 3 rounds"):
        horizon_budget(4, 2, 3)
    demos, rollouts, evaluations = horizon_plan(load_scenario("highway"), 10, labels=400, rounds=2,
                                                eval_episodes=20, advantage_episodes=30)  # fmt: skip
    assert list(demos.seeds) == list(range(40)) and list(rollouts.seeds) == list(range(9980, 10000))
    assert list(evaluations.seeds) == list(range(EVAL, EVAL + 30)), (
        "the sup|A*| probes drive evaluation seeds too"
    )


def test_the_interval_widens_when_training_runs_disagree():
    """K training runs that disagree in their gaps widen the exponent's interval beyond the episode noise alone."""
    rng = np.random.default_rng(1)
    h = [10, 20, 40, 80]
    experts = [np.zeros(40) for _ in h]
    same = [np.stack([rng.normal(0.05 * x**2, 1.0, 40) for _ in range(3)]) for x in h]
    # one run of three grows like H^3 instead of H^2
    mixed = [np.stack([rng.normal(0.05 * x**2, 1.0, 40), rng.normal(0.05 * x**2, 1.0, 40),
                       rng.normal(0.005 * x**3, 1.0, 40)]) for x in h]  # fmt: skip
    tight = bootstrap_exponent(h, same, experts, rng=np.random.default_rng(0), replicates=300)
    wide = bootstrap_exponent(h, mixed, experts, rng=np.random.default_rng(0), replicates=300)
    assert tight["training_seeds"] == wide["training_seeds"] == 3
    assert tight["exponent_ci95"][0] < 2.0 < tight["exponent_ci95"][1]
    width = lambda f: f["exponent_ci95"][1] - f["exponent_ci95"][0]  # noqa: E731
    assert width(wide) > 3 * width(tight)
    assert wide["exponent_per_training_seed"][2] == pytest.approx(3.0, abs=0.1)
