"""The fast highway-env engine against stock highway-env 1.12.1: identical trajectories, bit for bit.

Every vehicle's position, heading, speed and crashed flag after every simulation step, on every
shipped highway-env scenario, under the autopilot, the expert and a student. A few short
episodes here; ``-m slow`` runs 100 full-length seeds per scenario (also
``benchmarks/sim_throughput.py --verify-seeds 100``).
"""

from __future__ import annotations

import copy
from functools import cache

import numpy as np
import pytest
from learning.conftest import random_labels

from drive_il.config import Engine, Scenario
from drive_il.experts.expert import Expert
from drive_il.learning.bc import train_student
from drive_il.policies.autopilot import Autopilot
from drive_il.rollout.engine_check import trace_episode, with_engine
from drive_il.scenarios import load_scenario, shipped_scenarios
from drive_il.sensors import make_sensor
from drive_il.sim.actions import MetaAction
from drive_il.sim.factory import make_backend
from drive_il.sim.fast import is_fast

HIGHWAY_SCENARIOS = sorted(n for n, p in shipped_scenarios().items() if load_scenario(p).road is not None)


def short(name: str, duration_s: float = 6.0) -> Scenario:
    s = load_scenario(name)
    return s.model_copy(update={"road": s.road.model_copy(update={"duration_s": duration_s})})


@cache
def random_student(name: str):
    """A student trained on random labels: it changes lanes and speeds erratically, which is the point."""
    scenario = load_scenario(name)
    continuous = scenario.action.space.value == "continuous"
    data = random_labels(
        make_sensor(scenario.sensor).spec, np.random.default_rng(0), n=200, continuous=continuous
    )
    student = scenario.student.model_copy(update={"epochs": 2, "hidden": (8,)})
    return train_student(
        data, scenario=scenario.model_copy(update={"student": student}), name="random"
    ).student


POLICIES = {
    "autopilot": lambda name: Autopilot(),
    "expert": lambda name: Expert.for_scenario(load_scenario(name)),
    "student": random_student,
}


@pytest.mark.parametrize("policy", sorted(POLICIES))
@pytest.mark.parametrize("name", HIGHWAY_SCENARIOS)
def test_fast_engine_gives_stock_trajectories(name: str, policy: str):
    scenario = short(name)
    for seed in (scenario.seeds.train.start + 11, scenario.seeds.train.start + 12):
        stock = trace_episode(with_engine(scenario, Engine.STOCK), POLICIES[policy](name), seed)
        fast = trace_episode(with_engine(scenario, Engine.FAST), POLICIES[policy](name), seed)
        assert len(stock.frames) > 0
        assert stock.first_difference(fast) is None, f"{name}/{policy}/seed {seed}: first differs at sim step"


def test_the_check_sees_a_one_ulp_difference():
    scenario = short("highway", 3.0)
    stock = trace_episode(with_engine(scenario, Engine.STOCK), Autopilot(), 5)
    bent = list(stock.frames)
    row = np.frombuffer(bent[4], np.float64).copy()
    row[7] = np.nextafter(row[7], np.inf)
    bent[4] = row.tobytes()
    assert type(stock)(frames=tuple(bent), decisions=stock.decisions).first_difference(stock) == 4


def _drive(backend, actions) -> list[np.ndarray]:
    out = []
    for action in actions:
        result = backend.step(action)
        out.append(result.world.vehicles.position_m)
        if result.done:
            break
    return out


def test_the_default_engine_is_fast_and_clones_stay_fast_and_exact():
    scenario = short("highway-dense", 8.0)
    assert load_scenario("highway").road.engine is Engine.FAST
    actions = [MetaAction.FASTER, MetaAction.IDLE, MetaAction.LANE_LEFT, MetaAction.IDLE]
    runs = {}
    for engine in Engine:
        with make_backend(with_engine(scenario, engine)) as backend:
            backend.reset(3)
            backend.step(MetaAction.IDLE)
            twin = backend.clone()
            assert is_fast(twin._env) is (engine is Engine.FAST)
            copied = copy.deepcopy(twin)
            from_twin, from_copy, from_original = (_drive(b, actions) for b in (twin, copied, backend))
            assert len(from_twin) >= 2
            for a, b, c in zip(from_twin, from_copy, from_original, strict=True):
                np.testing.assert_array_equal(a, b)
                np.testing.assert_array_equal(a, c)
            runs[engine] = from_twin
    for a, b in zip(runs[Engine.FAST], runs[Engine.STOCK], strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.slow
@pytest.mark.parametrize("name", HIGHWAY_SCENARIOS)
def test_fast_engine_on_100_full_seeds(name: str):
    """100 full-length episodes per scenario, the autopilot, the expert and a student taking turns."""
    scenario = load_scenario(name)
    kinds = sorted(POLICIES)
    differing = []
    for k, seed in enumerate(range(scenario.seeds.train.start + 1000, scenario.seeds.train.start + 1100)):
        kind = kinds[k % len(kinds)]
        stock = trace_episode(with_engine(scenario, Engine.STOCK), POLICIES[kind](name), seed)
        fast = trace_episode(with_engine(scenario, Engine.FAST), POLICIES[kind](name), seed)
        if stock.first_difference(fast) is not None:
            differing.append((kind, seed))
    assert not differing, f"{name}: {len(differing)} of 100 episodes differ: {differing[:5]}"
