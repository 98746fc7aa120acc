"""DAgger end to end at a tiny budget on the real highway-env: aggregation, label counting, takeover logs."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from drive_il.config import Gate
from drive_il.learning.collect import record_episodes
from drive_il.learning.dagger import beta_for, run_dagger
from drive_il.policies.registry import policy_factory
from drive_il.recording.dataset import load_dataset
from drive_il.recording.reader import iter_messages
from drive_il.recording.writer import Topic

from .conftest import tiny_highway


def tiny(gate: Gate = Gate.SAFETY):
    return tiny_highway(
        duration_s=8,
        dagger={
            "rounds": 2,
            "demo_episodes": 3,
            "episodes_per_round": 2,
            "gate": gate,
            "takeover_ttc_s": 3.0,
        },
    )


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> tuple[Path, object]:
    scenario = tiny()
    out = tmp_path_factory.mktemp("dagger")
    (chunk,) = record_episodes(scenario, policy_factory("expert"), [0, 1, 2], out / "demos.mcap", workers=1)
    result = run_dagger(scenario, out_dir=out, demos=[chunk.path], workers=2)
    return out, result


def test_beta_schedules():
    from drive_il.config import BetaSchedule

    assert beta_for(0, BetaSchedule.ZERO, rounds=4, decay=0.5) == 1.0, "round 0 is pure expert"
    assert beta_for(2, BetaSchedule.EXPONENTIAL, rounds=4, decay=0.5) == 0.25
    assert beta_for(2, BetaSchedule.LINEAR, rounds=4, decay=0.5) == 0.5
    assert beta_for(3, BetaSchedule.ZERO, rounds=4, decay=0.5) == 0.0


def test_each_round_aggregates_all_earlier_labels(run):
    out, _result = run
    rounds = json.loads((out / "rounds.json").read_text())
    assert [r["round"] for r in rounds] == [0, 1, 2]
    demo_labels = len(load_dataset([out / "demos_part0.mcap"]))
    round_labels = [len(load_dataset(sorted(out.glob(f"round_{k}_part*.mcap")))) for k in (1, 2)]
    assert rounds[0]["labels"] == demo_labels
    assert rounds[1]["labels"] == demo_labels + round_labels[0]
    assert rounds[2]["labels"] == demo_labels + sum(round_labels), "follow-the-leader: everything so far"
    for k in (0, 1, 2):
        assert (out / f"policy_{k}" / "weights.safetensors").is_file()


def test_the_expert_labels_every_visited_state(run):
    out, _ = run
    for k in (1, 2):
        data = load_dataset(sorted(out.glob(f"round_{k}_part*.mcap")), labelled_only=False)
        assert len(data) > 0 and (data.label_meta >= 0).all()
        assert data.round.tolist() == [k] * len(data)


def test_round_logs_record_who_drove_and_why(run):
    out, result = run
    drivers, reasons = set(), set()
    for _, _, control in iter_messages(out / "round_1_part0.mcap", [Topic.CONTROL]):
        drivers.add(control.driver)
        reasons.add(control.reason)
        assert control.round == 1 and control.beta == pytest.approx(0.5)
    assert drivers <= {"student", "expert"} and "student" in drivers
    assert reasons - {""} <= {"mixing", "predicted_collision", "low_ttc", "holding"}
    stats = result.rounds[1]
    assert 0.0 < stats.expert_share < 1.0 and stats.agreement_on_own is not None
    assert np.isfinite(stats.takeovers_per_min)
