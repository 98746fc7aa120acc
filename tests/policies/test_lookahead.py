"""The brute-force lookahead reference on the real highway-env: it drives, is reproducible, and only
ever steps clones of the simulator."""

from __future__ import annotations

import numpy as np
import pytest

from drive_il.config import Scenario
from drive_il.errors import PolicyError
from drive_il.policies.lookahead import LookaheadPolicy
from drive_il.policies.registry import policy_factory
from drive_il.rollout.runner import run_episodes
from drive_il.scenarios import load_scenario
from drive_il.sim.actions import MetaAction
from drive_il.sim.factory import make_backend

SEED = 100000


def _shallow(scenario: Scenario) -> LookaheadPolicy:
    """Depth 2 instead of the default 4 halves the cost; the code paths are the same."""
    return LookaheadPolicy(depth_steps=2)


@pytest.fixture(scope="module")
def scenario() -> Scenario:
    return load_scenario("highway")


def test_registered_for_discrete_scenarios(scenario):
    policy = policy_factory("lookahead")(scenario)
    assert isinstance(policy, LookaheadPolicy) and policy.name == "lookahead" and policy.depth_steps == 4


def test_drives_an_episode_reproducibly(scenario):
    (first,) = run_episodes(scenario, _shallow, [SEED])
    (second,) = run_episodes(scenario, _shallow, [SEED])
    assert first.policy == "lookahead" and first.steps > 0
    assert np.isfinite(first.decision_ms).all() and (first.decision_ms > 0).all()
    for field in ("time_s", "position_m", "speed_mps", "lane_index", "reward"):
        assert np.array_equal(getattr(first, field), getattr(second, field)), field
    assert (first.outcome, first.events) == (second.outcome, second.events)


def test_a_decision_leaves_the_real_backend_untouched(scenario):
    policy = _shallow(scenario)
    with make_backend(scenario) as searched, make_backend(scenario) as untouched:
        for backend in (searched, untouched):
            backend.reset(SEED)
            backend.step(MetaAction.IDLE)
        before = searched.world()
        policy.act(searched)
        same, field = before.same_as(searched.world())
        assert same, f"act() changed the real backend's {field}"
        # Nor any hidden state (RNGs, controllers): the future is the one an unsearched twin sees.
        for _ in range(3):
            a, b = searched.step(MetaAction.IDLE), untouched.step(MetaAction.IDLE)
            same, field = a.world.same_as(b.world)
            assert same and a.reward == b.reward, f"searching changed the future's {field or 'reward'}"


def test_refuses_continuous_scenarios():
    with pytest.raises(PolicyError, match=r"^--policy lookahead: "):
        policy_factory("lookahead")(load_scenario("highway-continuous"))
