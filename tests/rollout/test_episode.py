"""The episode loop records what the policy's Decision says, and asks the labeler only when it says nothing."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from drive_il.experts.expert import Expert
from drive_il.policies.base import Observes, Policy
from drive_il.recording.reader import iter_messages
from drive_il.recording.writer import LogWriter, Topic
from drive_il.rollout.decision import CostToGo, Decision, Driver, Label
from drive_il.rollout.episode import Recording, run_episode
from drive_il.scenarios import load_scenario
from drive_il.sensors import make_sensor
from drive_il.sim.actions import MetaAction
from drive_il.sim.factory import make_backend

COSTS = np.arange(5.0)


class Scripted(Policy):
    """Idles, claims the expert drove it by beta-mixing, labels FASTER and reports a cost-to-go every step."""

    name = "scripted"
    observes = Observes.SENSOR

    def __init__(self, *, labels: bool) -> None:
        self.labels = labels

    def choose(self, observation) -> Decision:
        return Decision(
            action=MetaAction.IDLE,
            driver=Driver.EXPERT,
            reason="mixing",
            label=Label(action=MetaAction.FASTER) if self.labels else None,
            cost_to_go=CostToGo(costs=COSTS, rollout_steps=7),
        )


def _record(path: Path, policy: Policy) -> int:
    scenario = load_scenario("highway")
    scenario = scenario.model_copy(update={"road": scenario.road.model_copy(update={"duration_s": 4})})
    spec = make_sensor(scenario.sensor).spec
    with (
        make_backend(scenario) as backend,
        LogWriter(path, scenario=scenario, sensor_spec=spec, backend_version=backend.version) as log,
    ):
        recording = Recording(log=log, labeler=Expert.for_scenario(scenario))
        return run_episode(backend, scenario, policy, 5, recording=recording).steps


def _topic(path: Path, topic: Topic) -> list:
    return [m for _, _, m in iter_messages(path, [topic])]


def test_every_recorded_field_comes_from_the_decision(tmp_path: Path):
    log = tmp_path / "scripted.mcap"
    steps = _record(log, Scripted(labels=True))
    labels = _topic(log, Topic.EXPERT_LABEL)
    assert len(labels) == steps and {m.meta_action_name for m in labels} == {"FASTER"}, (
        "the decision's label wins"
    )
    assert {(m.driver, m.reason) for m in _topic(log, Topic.CONTROL)} == {("expert", "mixing")}
    assert {m.meta_action_name for m in _topic(log, Topic.EXECUTED_ACTION)} == {"IDLE"}
    costs = _topic(log, Topic.COST_TO_GO)
    assert len(costs) == steps and costs[0].rollout_steps == 7 and list(costs[0].cost) == COSTS.tolist()
    assert not _topic(log, Topic.EXPERT_PLAN), "a label without a plan logs no plan"


def test_a_decision_without_a_label_is_labelled_by_the_recordings_labeler(tmp_path: Path):
    log = tmp_path / "unlabelled.mcap"
    steps = _record(log, Scripted(labels=False))
    assert len(_topic(log, Topic.EXPERT_LABEL)) == len(_topic(log, Topic.EXPERT_PLAN)) == steps


def test_a_kept_backend_drives_the_episodes_a_fresh_one_drives_and_is_replaced_for_another_scenario():
    from drive_il.policies.registry import policy_factory
    from drive_il.rollout.chunk import Backends, ChunkJob, drive_chunk

    from .conftest import same_episode

    highway, merge = load_scenario("highway"), load_scenario("merge")
    backends = Backends()
    try:
        kept = [
            drive_chunk(
                ChunkJob(scenario=highway, factory=policy_factory("expert"), seeds=(seed,)), backends=backends
            )
            for seed in (5, 6)
        ]
        first = backends.get(highway)
        assert backends.get(highway) is first
        fresh = drive_chunk(ChunkJob(scenario=highway, factory=policy_factory("expert"), seeds=(6,)))
        assert same_episode(kept[1].records[0], fresh.records[0])
        assert backends.get(merge) is not first
    finally:
        backends.close()
