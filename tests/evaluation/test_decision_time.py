"""Decision time as the run report and the benchmark take it: serial, episode by episode, one act() per decision."""

from __future__ import annotations

import time

import pytest

from drive_il.evaluation.decision_time import decision_time_document, time_decisions
from drive_il.policies.base import Observes, Policy
from drive_il.rollout.decision import Decision, Driver
from drive_il.scenarios import load_scenario
from drive_il.sim.actions import MetaAction


class Slow(Policy):
    """IDLE after ``ms`` of busy waiting; counts its episodes."""

    observes = Observes.SENSOR

    def __init__(self, ms: float) -> None:
        self.name, self.ms, self.seeds = f"slow-{ms}", ms, []

    def reset(self, *, seed: int) -> None:
        self.seeds.append(seed)

    def choose(self, observation) -> Decision:
        end = time.perf_counter() + self.ms / 1e3
        while time.perf_counter() < end:
            pass
        return Decision(action=MetaAction.IDLE, driver=Driver.STUDENT)


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("highway")


def test_each_policy_drives_every_seed_in_turn_and_only_its_act_is_timed(scenario):
    fast, slow = Slow(0.0), Slow(2.0)
    timing = time_decisions(scenario, {"fast": fast, "slow": slow}, [100000, 100001])
    assert fast.seeds == slow.seeds == [100000, 100001]
    assert timing["fast"].episodes == timing["slow"].episodes == 2
    assert timing["slow"].decision_ms_mean >= 2.0 > timing["fast"].decision_ms_mean
    doc = decision_time_document(timing, [100000, 100001])
    assert doc["seeds"] == [100000, 100001]
    assert doc["policies"]["slow"]["decisions"] == timing["slow"].steps > 0
    assert doc["policies"]["slow"]["decision_ms_mean"] == timing["slow"].decision_ms_mean
