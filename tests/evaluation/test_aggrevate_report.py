"""The AggreVaTe-vs-DAgger report section, from a synthetic ``aggrevate_vs_dagger.json``."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from drive_il.evaluation.aggrevate_report import AggreVaTeVsDAgger, aggrevate_section, verdict
from drive_il.evaluation.experiments_report import load_experiments
from drive_il.evaluation.metrics import mcnemar_exact_p as mcnemar_p
from drive_il.evaluation.run_report import write_report
from drive_il.evaluation.typed_json import RunFolderError, parse


def _doc(only_agg: int, only_dag: int, n: int = 200) -> dict:
    spent = {
        "expert_s": 30.0,
        "visited_states": 1200,
        "rollout_steps": 0,
        "expert_decisions": 1200,
        "labels": 2400,
        "collection_collisions": 0,
    }
    agg_rate, dag_rate = (10 + only_agg) / n, (10 + only_dag) / n
    return {
        "scenario": "highway",
        "seeds": "eval",
        "aggrevate": {
            "rollout_steps": 6,
            "query_every_steps": 3,
            "loss": "soft-argmin",
            "temperature": 0.005,
        },
        "rounds": 2,
        "demo_episodes": 40,
        "expert_compute": {
            "dagger": spent,
            "aggrevate": {**spent, "visited_states": 120, "rollout_steps": 1072},
        },
        "evaluation": {
            name: {
                "collisions": round(rate * n),
                "n": n,
                "rate": rate,
                "wilson95": [rate / 2, rate * 1.5],
                "mean_cost": 1.0,
            }
            for name, rate in (("dagger", dag_rate), ("aggrevate", agg_rate))
        },
        "comparisons": [
            {
                "a": "aggrevate",
                "b": "dagger",
                "metric": "collision_rate",
                "test": "exact McNemar",
                "n": n,
                "p_value": mcnemar_p(only_agg, only_dag),
                "value_a": agg_rate,
                "value_b": dag_rate,
                "difference": agg_rate - dag_rate,
                "only_a": only_agg,
                "only_b": only_dag,
            }
        ],
        "cost_to_go": {
            "priced_states": 40,
            "expert_action_cheapest": 0.6,
            "all_five_equal": 0.0,
            "some_action_collides": 0.375,
            "expert_action_collides": 0.0,
            "mean_excess_of_expert_action": 0.0008,
            "median_spread": 0.009,
            "soft_target_on_expert_action": 0.27,
            "soft_target_on_expert_action_no_collision": 0.24,
        },
    }


def test_the_verdict_follows_the_paired_test():
    losing = parse(AggreVaTeVsDAgger, _doc(44, 15), "x.json")
    assert "AggreVaTe **loses** to DAgger" in verdict(losing) and "44 seeds" in verdict(losing)
    winning = parse(AggreVaTeVsDAgger, _doc(3, 30), "x.json")
    assert "AggreVaTe beats DAgger" in verdict(winning)
    tied = parse(AggreVaTeVsDAgger, _doc(12, 10), "x.json")
    assert "neither is separable" in verdict(tied)


def test_the_section_says_why_with_the_recorded_numbers():
    section = aggrevate_section(parse(AggreVaTeVsDAgger, _doc(44, 15), "x.json"))
    text = " ".join(section.paragraphs)
    assert (
        "visited 120 states" in text and "cheapest in 60%" in text and "0.27 on the expert's action" in text
    )
    assert [row[0] for row in section.tables[0][1]] == ["dagger", "aggrevate"]


def test_drive_il_report_renders_the_file_and_rejects_a_malformed_one(tmp_path: Path):
    (tmp_path / "aggrevate_vs_dagger.json").write_text(json.dumps(_doc(44, 15)))
    assert load_experiments(tmp_path).aggrevate_vs_dagger is not None
    write_report(tmp_path)
    assert "AggreVaTe against DAgger" in (tmp_path / "report.html").read_text()
    bad = _doc(44, 15)
    bad["cost_to_go"]["priced_states"] = "many"
    (tmp_path / "aggrevate_vs_dagger.json").write_text(json.dumps(bad))
    with pytest.raises(RunFolderError, match=r"cost_to_go\.priced_states"):
        load_experiments(tmp_path)
