"""The label-budget experiment: its statistics on synthetic runs, and a tiny real run on lane keeping."""

from __future__ import annotations

import json
from dataclasses import asdict, replace

import numpy as np
import pytest

from drive_il.errors import ConfigError
from drive_il.experiments.budget import BudgetRun, aggregate, run_budget
from drive_il.experiments.budget_compare import budget_comparisons, pairs_at
from drive_il.experiments.horizon_fit import two_level_bootstrap
from drive_il.scenarios import load_scenario


def _run(learner: str, seed: int, collided: list[bool]) -> BudgetRun:
    return BudgetRun(learner=learner, budget=100, train_seed=seed, labels=100 + seed, expert_s=1.0, folder="-",
                     collided=tuple(collided), cost=tuple(float(c) for c in collided))  # fmt: skip


def test_two_level_bootstrap_widens_with_disagreeing_runs():
    rng = np.random.default_rng(0)
    agree = [np.r_[np.ones(10), np.zeros(90)] for _ in range(3)]
    disagree = [np.zeros(100), np.zeros(100), np.r_[np.ones(30), np.zeros(70)]]
    point, (lo, hi) = two_level_bootstrap(agree, rng=rng)
    assert point == pytest.approx(0.1) and lo < 0.1 < hi
    point2, (lo2, hi2) = two_level_bootstrap(disagree, rng=rng)
    assert point2 == pytest.approx(0.1) and hi2 - lo2 > 1.5 * (hi - lo)


def test_aggregate_pools_runs_per_learner_and_budget():
    runs = [_run("dagger", 0, [True, False]), _run("dagger", 1, [False, False]), _run("bc", 0, [True, True])]
    points = aggregate(runs, rng=np.random.default_rng(0))
    assert [(p.learner, p.runs, p.episodes) for p in points] == [("bc", 1, 2), ("dagger", 2, 4)]
    dagger = points[1]
    assert dagger.collision_rate == pytest.approx(0.25) and dagger.labels == pytest.approx(100.5)


def test_paired_tests_at_each_budget_have_known_mcnemar_values():
    # 2 runs x 5 seeds: BC crashes on 3 pairs DAgger survives, DAgger on none BC survives: p = 2 / 2^3
    bc = [_run("bc", r, [True, True, False, True, False]) for r in (0, 1)]
    bc[1] = _run("bc", 1, [True, False, False, True, False])
    dagger = [_run("dagger", r, [True, False, False, False, False]) for r in (0, 1)]
    hg = [_run("hg-dagger", r, [True, False, False, False, False]) for r in (0, 1)]
    found = budget_comparisons([*bc, *dagger, *hg], rng=np.random.default_rng(0))["100"]
    assert [(c.a, c.b, c.metric) for c in found] == [
        ("dagger", "bc", "collision_rate"), ("dagger", "bc", "cost"),
        ("hg-dagger", "dagger", "collision_rate"), ("hg-dagger", "dagger", "cost"),
    ]  # fmt: skip
    mcnemar, cost = found[0], found[1]
    assert (mcnemar.n, mcnemar.only_a, mcnemar.only_b) == (10, 0, 3)
    assert mcnemar.p_value == pytest.approx(0.25) and mcnemar.value_b == pytest.approx(0.5)
    assert cost.n == 10 and cost.difference == pytest.approx(0.2 - 0.5)
    assert found[2].p_value == 1.0 and found[2].only_a == found[2].only_b == 0


def test_pairs_follow_the_seeds_a_run_kept():
    # DAgger lost seed 11 to a simulator error: seed 12 pairs with seed 12, not with the second entry
    bc = replace(_run("bc", 0, [False, False, True]), seeds=(10, 11, 12))
    dagger = replace(_run("dagger", 0, [False, True]), seeds=(10, 12))
    (test, _) = budget_comparisons([bc, dagger], rng=np.random.default_rng(0))["100"]
    assert test.n == 2 and test.only_a == test.only_b == 0
    assert pairs_at(["bc", "exp-weights"]) == [] and pairs_at(["dagger", "bc", "query"])[-1] == (
        "query",
        "dagger",
    )


def test_bad_options_are_refused_before_anything_runs(tmp_path):
    scenario = load_scenario("lane-keeping")
    with pytest.raises(ConfigError, match="--budgets"):
        run_budget(scenario, budgets=[0], out_dir=tmp_path)
    with pytest.raises(ConfigError, match="--learners"):
        run_budget(scenario, budgets=[400], out_dir=tmp_path, learners=["bc", "gail"])


@pytest.mark.slow
def test_a_tiny_real_budget_run(tmp_path):
    result = run_budget(load_scenario("lane-keeping"), budgets=[200], out_dir=tmp_path, train_seeds=2,
                        eval_episodes=3, rounds=1, learners=["bc", "dagger", "hg-dagger"])  # fmt: skip
    doc = json.loads((tmp_path / "budget.json").read_text())
    assert doc == json.loads(json.dumps(result))
    assert (tmp_path / "budget.png").stat().st_size > 0
    assert {(r["learner"], r["train_seed"]) for r in doc["runs"]} == {
        (a, s) for a in ("bc", "dagger", "hg-dagger") for s in (0, 1)
    }
    tests = doc["comparisons"]["200"]
    assert [(c["a"], c["b"], c["metric"], c["n"]) for c in tests] == [
        ("dagger", "bc", "collision_rate", 6), ("dagger", "bc", "cost", 6),
        ("hg-dagger", "dagger", "collision_rate", 6), ("hg-dagger", "dagger", "cost", 6),
    ]  # fmt: skip
    assert all(0 < c["p_value"] <= 1 for c in tests if c["metric"] == "cost")
    assert all(len(r["collided"]) == 3 and r["expert_s"] > 0 for r in doc["runs"])
    hg = [r for r in doc["runs"] if r["learner"] == "hg-dagger"]
    assert all(r["labels"] < 200 for r in hg), (
        "HG-DAgger learns from takeovers only: fewer labels than the budget"
    )


def test_the_report_renders_a_budget_folder(tmp_path):
    from drive_il.evaluation.run_report import write_report

    runs = [_run("dagger", 0, [True, False]), _run("bc", 0, [True, True])]
    tests = budget_comparisons(runs, rng=np.random.default_rng(0))
    doc = {"scenario": "highway", "budgets": [100], "training_seeds": 1, "eval_episodes": 2,
           "points": [asdict(p) for p in aggregate(runs, rng=np.random.default_rng(0))],
           "comparisons": {b: [asdict(c) for c in found] for b, found in tests.items()}}  # fmt: skip
    (tmp_path / "budget.json").write_text(json.dumps(doc))
    paths = write_report(tmp_path)
    summary = paths.summary_md.read_text()
    assert "Label budget (budget.json)" in summary and "| dagger | 100 |" in summary
    assert "| 100 | dagger | bc | collision_rate | exact McNemar | 2 |" in summary, "the paired test, with n"
    assert "| 100 | dagger | bc | cost | paired bootstrap | 2 |" in summary
    assert json.loads(paths.metrics_json.read_text())["experiments"]["budget"]["training_seeds"] == 1


def test_query_dagger_spends_dagger_s_labels_on_more_roll_outs(tmp_path):
    """query-dagger beside label-every-state DAgger: the same demonstrations and label budget, three times
    the roll-outs, so fewer labels than visited states in every round."""
    from drive_il.experiments.budget import QUERY_SPREAD

    highway = load_scenario("highway")
    short = highway.model_copy(update={"road": highway.road.model_copy(update={"duration_s": 6}),
                                       "student": highway.student.model_copy(update={"epochs": 3, "hidden": (16,)})})  # fmt: skip
    said: list[str] = []
    result = run_budget(short, budgets=[48], out_dir=tmp_path, train_seeds=1, eval_episodes=2, rounds=1,
                        learners=["dagger", "query-dagger"], on_event=said.append)  # fmt: skip
    assert {r["learner"] for r in result["runs"]} == {"dagger", "query-dagger"}
    # every phase of the cell says it starts, DAgger's rounds included: a long cell is never silent
    assert {"B=48, training seed 0: dagger", "B=48, training seed 0: query-dagger"} <= set(said)
    assert any(m.startswith("B=48, training seed 0: the expert drives") for m in said)
    assert any(m.startswith("round 1:") for m in said)
    rounds = {name: json.loads((tmp_path / "train_seed_0" / "B48" / name / "rounds.json").read_text())[1]
              for name in ("dagger", "query-dagger")}  # fmt: skip
    assert rounds["query-dagger"]["episodes"] == QUERY_SPREAD * rounds["dagger"]["episodes"]
    assert rounds["query-dagger"]["expert_labels"] < rounds["query-dagger"]["visited_states"]
    assert rounds["dagger"]["expert_labels"] == rounds["dagger"]["visited_states"]
