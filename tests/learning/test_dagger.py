"""DAgger end to end at a tiny budget on the real highway-env: aggregation, label counting, takeover logs."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import pytest

from drive_il.config import Gate
from drive_il.learning.dagger import beta_for, make_mixed, run_dagger
from drive_il.learning.gates import TakeoverReason
from drive_il.learning.students import StudentFiles
from drive_il.policies.registry import policy_factory
from drive_il.recording.dataset import load_dataset
from drive_il.recording.reader import iter_messages
from drive_il.recording.writer import Topic
from drive_il.rollout.collection import record_episodes
from drive_il.rollout.decision import Driver
from drive_il.rollout.executors import ProcessPool
from drive_il.sim.safety import TTC_CAP_S

from .conftest import first_state, random_student, tiny_highway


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
    (chunk,) = record_episodes(scenario, policy_factory("expert"), [0, 1, 2], out / "demos.mcap")
    with ProcessPool(workers=2) as pool:
        result = run_dagger(scenario, out_dir=out, demos=[chunk.path], executor=pool)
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


def test_a_takeover_decision_names_the_expert_and_why_and_carries_its_label(tmp_path):
    # Takeover below a TTC above the cap: the gate takes the wheel at the first step, every time.
    scenario = tiny_highway(
        duration_s=4, dagger={"takeover_ttc_s": TTC_CAP_S + 5, "handback_ttc_s": TTC_CAP_S + 10}
    )
    mixed = make_mixed(StudentFiles.read(random_student(scenario, tmp_path / "s")), 0.0, scenario)
    with first_state(scenario, 4) as (backend, vector):
        mixed.reset(seed=4)
        proposal = mixed.student.act(vector)
        decision = mixed.decide((vector, backend.world()))
    plan = decision.label.plan
    expected = TakeoverReason.PREDICTED_COLLISION if plan.judges(proposal)[1] else TakeoverReason.LOW_TTC
    assert (decision.driver, decision.reason) == (Driver.EXPERT, expected.value)
    assert decision.action is decision.label.action is plan.sequence[0], "the expert drives its own label"
    tally = mixed.tally()
    assert (tally.steps, tally.expert_steps, tally.takeovers) == (1, 1, 1)


def test_without_takeover_the_student_drives_and_the_expert_still_labels(tmp_path):
    scenario = tiny_highway(duration_s=4, dagger={"gate": Gate.NONE})
    mixed = make_mixed(StudentFiles.read(random_student(scenario, tmp_path / "s")), 0.0, scenario)
    with first_state(scenario, 4) as (backend, vector):
        mixed.reset(seed=4)
        decision = mixed.decide((vector, backend.world()))
        mixed.student.reset(seed=4)
        assert decision.action is mixed.student.act(vector)
    assert (decision.driver, decision.reason) == (Driver.STUDENT, "")
    assert decision.label.plan is not None and decision.label.action is decision.label.plan.sequence[0]
    tally = mixed.tally()
    assert (tally.steps, tally.expert_steps, tally.takeovers) == (1, 0, 0)
    assert tally.agreements == int(decision.action is decision.label.action)


def test_round_logs_come_in_round_order(tmp_path):
    from drive_il.learning.dagger import round_logs

    for name in (
        "round_10_part0.mcap",
        "round_2_part1.mcap",
        "round_2_part0.mcap",
        "round_1.mcap",
        "demos_part0.mcap",
    ):
        (tmp_path / name).write_bytes(b"")
    assert [p.name for p in round_logs(tmp_path)] == [
        "round_1.mcap",
        "round_2_part0.mcap",
        "round_2_part1.mcap",
        "round_10_part0.mcap",
    ]


def test_rounds_count_the_labels_they_asked_for(run):
    """Each round's expert_labels is its own share of the aggregate; visited_states its roll-outs' states."""
    rounds = run[1].rounds
    assert rounds[0].expert_labels == rounds[0].labels
    for before, now in itertools.pairwise(rounds):
        assert now.expert_labels == now.labels - before.labels
        assert now.visited_states == now.steps > 0
