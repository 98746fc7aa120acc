"""Query rules on synthetic arrays (which states get the expert), and the ``dagger.query`` settings' checks."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from drive_il.config import ConfigError, QueryMode, parse_scenario
from drive_il.learning.queries import (
    QueryRule,
    budget_threshold,
    collision_probability,
    entropy_nats,
    queried_mask,
    rule_for,
)
from drive_il.rollout.decision import Query
from drive_il.scenarios import load_scenario


def test_entropy_is_zero_when_certain_and_ln5_when_uniform():
    logits = np.array([[0.0] * 5, [50.0, 0, 0, 0, 0], [1.0, 1.0, -60, -60, -60]])
    assert entropy_nats(logits) == pytest.approx([math.log(5), 0.0, math.log(2)], abs=1e-9)


def test_collision_probability_reads_the_chosen_action_s_risk_logit():
    risk = np.array([[0.0, 10.0, -10.0, 0, 0], [3.0, -3.0, 0, 0, 0]])
    p = collision_probability(risk, np.array([1, 1]))
    assert p == pytest.approx([1 / (1 + math.exp(-10)), 1 / (1 + math.exp(3))])


def test_budget_threshold_leaves_the_budget_s_share_above_it():
    entropies = np.linspace(0.0, 1.0, 101)
    t = budget_threshold(entropies, 0.2)
    assert (entropies >= t).sum() == 21 and t == pytest.approx(0.8)
    assert budget_threshold(entropies, 1.0) == 0.0 and budget_threshold(np.zeros(0), 0.1) == 0.0


def test_uncertain_asks_at_high_entropy_only():
    rule = QueryRule(mode=QueryMode.UNCERTAIN, entropy_nats=0.5)
    ent = np.array([0.1, 0.6, 0.5, 0.49, 1.2])
    none = np.zeros(5, bool)
    assert queried_mask(rule, ent, np.ones(5), np.full(5, 0.1), forced=none).tolist() == [
        False, True, True, False, True,
    ]  # fmt: skip
    assert rule.asks(entropy=0.6, risk=0, ttc_s=10, asked=0) is Query.UNCERTAIN


def test_risky_asks_at_predicted_risk_or_near_a_takeover_whatever_the_entropy():
    rule = QueryRule(mode=QueryMode.RISKY, risk=0.1, near_ttc_s=4.0)
    risks = np.array([0.01, 0.2, 0.01, 0.1])
    ttcs = np.array([10.0, 10.0, 3.9, 4.0])
    mask = queried_mask(rule, np.full(4, 1.6), risks, ttcs, forced=np.zeros(4, bool))
    assert mask.tolist() == [False, True, True, True]


def test_the_expert_s_own_steps_are_labelled_and_count_towards_the_quota():
    rule = QueryRule(mode=QueryMode.BUDGET, entropy_nats=0.5, quota=2)
    ent = np.array([0.9, 0.1, 0.9, 0.9, 0.9])
    forced = np.array([False, True, False, False, False])
    assert queried_mask(rule, ent, np.zeros(5), np.full(5, 9.0), forced=forced).tolist() == [
        True, True, False, False, False,
    ]  # fmt: skip
    forced_late = np.array([False, False, False, False, True])
    mask = queried_mask(rule, ent, np.zeros(5), np.full(5, 9.0), forced=forced_late)
    assert mask.tolist() == [True, False, True, False, True], "the gate drives past the quota"


def test_a_budget_rule_splits_the_round_s_budget_over_its_episodes_and_calibrates_its_threshold():
    ent = np.linspace(0.0, 1.0, 1001)
    rule = rule_for(QueryMode.BUDGET, entropy_nats=0.5, risk=0.02, near_ttc_s=4.0, budget=60,
                    episodes=10, calibration_entropies=ent, steps_per_episode=30)  # fmt: skip
    assert rule.quota == 6 and rule.entropy_nats == pytest.approx(0.8)
    assert rule_for(QueryMode.ALL, entropy_nats=0.5, risk=0.02, near_ttc_s=4.0) is None
    with pytest.raises(ValueError, match="budget"):
        rule_for(QueryMode.BUDGET, entropy_nats=0.5, risk=0.02, near_ttc_s=4.0)


def _with(dagger: str, extra: str = "") -> str:
    text = Path(load_scenario("highway").source).read_text()
    return text.replace("dagger:", "dagger:\n" + dagger, 1) + extra


@pytest.mark.parametrize(
    ("dagger", "extra", "message"),
    [
        ("  query: budget\n", "", "query: budget needs query_budget"),
        ("  query: uncertain\n  query_budget: 500\n", "", "applies only to query: budget"),
        ("  query: budget\n  query_budget: 10\n", "", "at least episodes_per_round"),
        ("  query: uncertain\n  query_entropy_nats: 1.7\n", "", "less than"),
        ("  query: risky\n  query_risk: 0\n", "", "greater than 0"),
        ("  query: sometimes\n", "", "is not one of"),
        ("  query: uncertain\n  label: takeover-only\n", "", "needs label: all"),
        ("  query: risky\n", "student:\n  safety_head: false\n", "needs student.safety_head"),
    ],
)
def test_query_settings_are_checked(dagger, extra, message):
    with pytest.raises(ConfigError, match=message):
        parse_scenario(_with(dagger, extra), source="q.yaml")


def test_valid_query_settings_load():
    s = parse_scenario(_with("  query: budget\n  query_budget: 800\n"), source="q.yaml")
    assert (s.dagger.query, s.dagger.query_budget) == (QueryMode.BUDGET, 800)
    assert load_scenario("highway").dagger.query is QueryMode.ALL, "the default labels every state"


def test_bc_s_budgets_match_the_labels_a_query_round_can_ask():
    from drive_il.learning.pipeline import bc_round_episodes

    default = load_scenario("highway").dagger
    assert bc_round_episodes(default, 30) == default.episodes_per_round  # every roll-out state is labelled
    budget = parse_scenario(_with("  query: budget\n  query_budget: 800\n"), source="q.yaml").dagger
    assert bc_round_episodes(budget, 30) == math.ceil(800 / 30)  # not its 3x roll-outs
    uncertain = parse_scenario(_with("  query: uncertain\n"), source="q.yaml").dagger
    assert bc_round_episodes(uncertain, 30) == uncertain.episodes_per_round  # at most every state


def test_a_student_s_proposal_is_the_action_it_takes_with_the_logits_behind_it(tmp_path):
    from drive_il.learning.students import Student

    from .conftest import first_state, random_student, tiny_highway

    scenario = tiny_highway(duration_s=4)
    student = Student.load(random_student(scenario, tmp_path / "s"), scenario=scenario)
    with first_state(scenario, 3) as (_backend, vector):
        frames = [vector, vector * np.float32(1.01), vector * np.float32(0.98)]
    student.reset(seed=3)
    taken = [student.act(f) for f in frames]
    student.reset(seed=3)
    proposed = [student.proposal(f) for f in frames]
    assert [a for a, _ in proposed] == taken
    batch = student.forward(np.stack(frames), np.stack([frames[0], *frames[:-1]]))
    assert np.stack([out[:5] for _, out in proposed]) == pytest.approx(batch, abs=1e-4)
