"""The expert's planner on the student's information, on the real highway-env."""

from __future__ import annotations

import pytest

from drive_il.config import KinematicsSensorConfig, LidarSensorConfig, Scenario
from drive_il.errors import PolicyError
from drive_il.experts.factory import make_expert
from drive_il.experts.on_sensor import ExpertOnSensor, make_expert_on_sensor, plans_on_sensor
from drive_il.policies.base import Observes, Policy
from drive_il.policies.registry import policy_factory
from drive_il.rollout.decision import Decision, Driver
from drive_il.rollout.runner import run_episodes
from drive_il.scenarios import load_scenario
from drive_il.sensors.revealed import Reveal
from drive_il.sim.actions import MetaAction

SEED = 200007
NOTHING_HIDDEN = Reveal(noise=False, dropout=False, nearest=False, hide_intentions=False, track=False)


@pytest.fixture(scope="module")
def scenario() -> Scenario:
    base = load_scenario("highway")  # 12 decisions: enough to see a difference, a few seconds each
    return base.model_copy(update={"road": base.road.model_copy(update={"duration_s": 12})})


def _lossless(scenario: Scenario) -> ExpertOnSensor:
    return make_expert_on_sensor(scenario, what=NOTHING_HIDDEN)


def _executed(scenario, factory, seed=SEED):
    (record,) = run_episodes(scenario, factory, [seed])
    return record


def test_with_nothing_hidden_it_drives_as_the_expert(scenario):
    expert, lossless = _executed(scenario, make_expert), _executed(scenario, _lossless)
    assert lossless.steps == expert.steps > 5
    assert lossless.speed_mps.tolist() == expert.speed_mps.tolist()  # the same actions, step for step


def test_on_the_students_view_it_drives_reproducibly_and_otherwise(scenario):
    factory = policy_factory("expert-on-sensor")
    assert isinstance(factory(scenario), ExpertOnSensor)
    runs = [run_episodes(scenario, factory, [SEED, SEED + 1]) for _ in range(2)]
    assert [r.speed_mps.tolist() for r in runs[0]] == [r.speed_mps.tolist() for r in runs[1]]
    expert = run_episodes(scenario, make_expert, [SEED, SEED + 1])
    # its noisy, partial view changes some decision of the two episodes (a test that it sees less)
    assert [r.speed_mps.tolist() for r in runs[0]] != [r.speed_mps.tolist() for r in expert]


def test_refuses_a_sensor_that_is_not_an_object_list(scenario):
    lidar = scenario.model_copy(update={"sensor": LidarSensorConfig()})
    assert plans_on_sensor(scenario) and not plans_on_sensor(lidar)  # the main job evaluates it only then
    with pytest.raises(PolicyError, match=r"expert-on-sensor: needs a kinematics sensor .* uses lidar"):
        make_expert_on_sensor(lidar)


class _Seen(Policy):
    """Records the step of every world it is asked about (a stand-in planner for the latency logic)."""

    name, observes = "seen", Observes.WORLD

    def __init__(self) -> None:
        self.steps: list[int] = []

    def choose(self, observation):
        self.steps.append(observation.step)
        return Decision(action=MetaAction.IDLE, driver=Driver.EXPERT)


@pytest.mark.parametrize(("latency", "planned_on"), [(0, [0, 1, 2, 3]), (1, [0, 0, 1, 2]), (2, [0, 0, 0, 1])])
def test_it_plans_on_the_view_the_sensors_latency_delivers(make_world, latency, planned_on):
    seen = _Seen()
    policy = ExpertOnSensor(
        expert=seen, sensor=KinematicsSensorConfig(latency_steps=latency), decision_dt_s=1.0
    )
    policy.reset(seed=0)
    for step in range(4):
        policy.choose(make_world([[0, 0], [20, 0]], speeds=[25, 25], step=step))
    assert seen.steps == planned_on  # as DelayedSensor: its first measurement until L decisions have passed
