"""The runner on the real highway-env: records are complete, reproducible and pool-safe."""

from __future__ import annotations

from functools import partial

import numpy as np
import pytest

from drive_il.config import Scenario
from drive_il.evaluation.records import Outcome
from drive_il.policies.base import Observes, Policy
from drive_il.policies.registry import policy_factory
from drive_il.rollout.decision import Decision, Driver
from drive_il.rollout.executors import ProcessPool
from drive_il.rollout.runner import run_episodes
from drive_il.scenarios import load_scenario
from drive_il.sensors import make_sensor
from drive_il.sim.actions import MetaAction
from drive_il.sim.world import World

from .conftest import same_episode


class Constant(Policy):
    """Always the same meta-action; keeps what it was shown so the test can inspect it."""

    observes = Observes.SENSOR

    def __init__(self, action: MetaAction) -> None:
        self.name = f"constant-{action.name.lower()}"
        self.action = action
        self.seen: list = []

    def choose(self, observation) -> Decision:
        self.seen.append(observation)
        return Decision(action=self.action, driver=Driver.STUDENT)


class WrongAction(Policy):
    name = "wrong"
    observes = Observes.WORLD

    def choose(self, observation) -> Decision:
        return Decision(action=3, driver=Driver.STUDENT)  # an int, not a MetaAction


def _constant(action: MetaAction, scenario: Scenario) -> Constant:
    return Constant(action)


@pytest.fixture(scope="module")
def scenario() -> Scenario:
    return load_scenario("highway")


def test_autopilot_records(scenario):
    records = run_episodes(scenario, policy_factory("autopilot"), [100000, 100001])
    assert [r.seed for r in records] == [100000, 100001]
    for r in records:
        assert r.policy == "autopilot" and r.scenario == "highway"
        assert r.outcome in (Outcome.TIME_LIMIT, Outcome.COLLISION)
        if r.outcome is Outcome.TIME_LIMIT:
            assert r.steps == scenario.road.decisions_per_episode
        assert np.isnan(r.decision_ms).all(), "the simulator decided; nothing to time"


def test_same_seeds_same_records(scenario):
    first = run_episodes(scenario, policy_factory("autopilot"), [3, 4])
    second = run_episodes(scenario, policy_factory("autopilot"), [3, 4])
    assert all(same_episode(a, b) for a, b in zip(first, second, strict=True))


def test_student_policies_get_the_scenario_sensor_array(scenario):
    policies: list[Constant] = []

    def factory(s: Scenario) -> Constant:
        policies.append(Constant(MetaAction.IDLE))
        return policies[-1]

    (record,) = run_episodes(scenario, factory, [8])
    spec = make_sensor(scenario.sensor).spec
    seen = policies[0].seen
    assert len(seen) == record.steps
    assert all(isinstance(o, np.ndarray) and o.shape == spec.shape and o.dtype == np.float32 for o in seen)
    assert not any(isinstance(o, World) for o in seen)
    assert np.isfinite(record.decision_ms).all() and (record.decision_ms >= 0).all()


def test_sensor_noise_is_reproducible_from_the_seed(scenario):
    runs = []
    for _ in range(2):
        holder: list[Constant] = []
        run_episodes(scenario, lambda s, h=holder: h.append(Constant(MetaAction.IDLE)) or h[-1], [9])
        runs.append(np.stack(holder[0].seen))
    np.testing.assert_array_equal(runs[0], runs[1])


def test_wrong_action_type_is_a_bug_not_an_episode_error(scenario):
    with pytest.raises(TypeError):
        run_episodes(scenario, lambda s: WrongAction(), [0])


def test_process_pool_gives_the_serial_records(scenario):
    seeds = [20, 21, 22]
    factory = partial(_constant, MetaAction.FASTER)
    serial = run_episodes(scenario, factory, seeds)
    with ProcessPool(workers=2) as pool:
        pooled = run_episodes(scenario, factory, seeds, executor=pool)
    assert all(same_episode(a, b) for a, b in zip(serial, pooled, strict=True))
