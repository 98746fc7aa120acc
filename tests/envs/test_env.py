"""The gymnasium environment: registered for every shipped scenario, checker-clean, and the roll-out loop's episodes."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import drive_il.envs  # noqa: F401  (registers drive_il/<scenario>)
from drive_il.experts.factory import make_expert
from drive_il.rollout.episode import run_episode
from drive_il.scenarios import load_scenario, shipped_scenarios
from drive_il.sim.factory import make_backend


def test_every_shipped_scenario_is_registered():
    assert {f"drive_il/{name}" for name in shipped_scenarios()} <= set(gym.envs.registry)


@pytest.mark.parametrize("name", ["highway", "lane-keeping"])
def test_the_environment_passes_gymnasium_s_checker(name):
    env = gym.make(f"drive_il/{name}", expert_labels=True)
    check_env(env.unwrapped, skip_render_check=True)
    obs, info = env.reset(seed=200000)
    assert env.observation_space.contains(obs) and "expert_action" in info
    env.close()


def test_driving_the_expert_s_labels_is_the_roll_out_loop_s_expert_episode():
    """Same seed, same actions: the sensor readings and the trajectory the roll-out loop records."""
    scenario = load_scenario("highway")
    with make_backend(scenario) as backend:
        record = run_episode(backend, scenario, make_expert(scenario), 200001)
    env = gym.make("drive_il/highway", expert_labels=True)
    _, info = env.reset(seed=200001)
    speeds, done, steps = [], False, 0
    while not done:
        _, _, terminated, truncated, info = env.step(info["expert_action"])
        speeds.append(env.unwrapped._world.vehicles.speed_mps[0])
        done, steps = terminated or truncated, steps + 1
    assert steps == record.steps and np.array_equal(np.asarray(speeds), record.speed_mps[1:])
    assert info["outcome"] == record.outcome.value
    env.close()


def test_a_vector_of_environments_steps_in_lockstep():
    envs = gym.vector.SyncVectorEnv([lambda: gym.make("drive_il/lane-keeping") for _ in range(2)])
    obs, _ = envs.reset(seed=[200000, 200001])
    assert obs.shape == (2, 4) and not np.array_equal(obs[0], obs[1])
    obs, reward, terminated, _, _ = envs.step(np.zeros((2, 1), np.float32))
    assert obs.shape == (2, 4) and reward.shape == terminated.shape == (2,)
    envs.close()


def test_a_scenario_file_opens_through_the_generic_id():
    env = gym.make("drive_il/scenario", scenario="scenarios/merge.yaml")
    assert env.unwrapped.scenario.name == "merge"
    env.close()
