"""Query-efficient DAgger end to end on the real highway-env: fewer labels than states, none of the rest aggregated."""

from __future__ import annotations

import json

import numpy as np
import pytest

from drive_il.config import BetaSchedule, QueryMode
from drive_il.learning.dagger import aggregate, round_logs, run_dagger
from drive_il.policies.registry import policy_factory
from drive_il.recording.dataset import load_dataset
from drive_il.recording.reader import iter_messages
from drive_il.recording.writer import Topic
from drive_il.rollout.collection import record_episodes
from drive_il.rollout.decision import Query

from .conftest import tiny_highway

SETTINGS = {
    QueryMode.UNCERTAIN: {"query_entropy_nats": 1.55},
    QueryMode.RISKY: {"query_risk": 0.6},
    QueryMode.BUDGET: {"query_budget": 4},
}


@pytest.fixture(scope="module")
def demos(tmp_path_factory):
    scenario = tiny_highway(duration_s=8)
    out = tmp_path_factory.mktemp("demos")
    (chunk,) = record_episodes(scenario, policy_factory("expert"), [0, 1], out / "demos.mcap")
    return chunk.path


@pytest.mark.parametrize("mode", list(SETTINGS))
def test_a_query_rule_labels_fewer_states_than_it_visits_and_aggregates_only_those(mode, demos, tmp_path):
    scenario = tiny_highway(
        duration_s=8,
        dagger={"rounds": 1, "demo_episodes": 2, "episodes_per_round": 2, "beta": BetaSchedule.ZERO,
                "query": mode, **SETTINGS[mode]},
    )  # fmt: skip
    result = run_dagger(scenario, out_dir=tmp_path, demos=[demos])
    one = json.loads((tmp_path / "rounds.json").read_text())[1]
    assert 0 < one["expert_labels"] < one["visited_states"] == 16
    assert one["queries"] == one["expert_labels"], "every expert call is a label, and only those"
    if mode is QueryMode.UNCERTAIN:
        assert one["query_entropy_nats"] == 1.55
    if mode is QueryMode.BUDGET:
        assert 0.0 <= one["query_entropy_nats"] <= np.log(5), "calibrated on the demonstrations' states"
        assert one["expert_labels"] <= 4 + result.rounds[1].expert_share * 16, (
            "the quota, past it only to drive"
        )
    logs = round_logs(tmp_path)
    states = load_dataset(logs, labelled_only=False)
    labelled = states.label_meta >= 0
    assert len(states) == 16 and labelled.sum() == one["expert_labels"]
    asked = [c.query for _, _, c in iter_messages(logs[0], [Topic.CONTROL])]
    assert [q != Query.SKIPPED.value for q in asked] == labelled.tolist(), (
        "the log says which states were asked"
    )
    assert set(asked) <= {Query.SKIPPED.value, Query.DRIVES.value, mode.value}
    drove = [c.driver == "expert" for _, _, c in iter_messages(logs[0], [Topic.CONTROL])]
    assert all(labelled[np.array(drove, bool)]), "the expert drives only where it was asked"
    data = aggregate([demos], logs, scenario)
    assert len(data) == len(load_dataset([demos])) + one["expert_labels"] == one["labels"]
    assert (data.label_meta >= 0).all(), "no unqueried state reaches the aggregate"
