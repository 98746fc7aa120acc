"""The gymnasium environment: registered for every shipped scenario, checker-clean, and the roll-out loop's episodes."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import drive_il.envs  # registers drive_il/<scenario>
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


def _drive(env: gym.Env, seed: int, action) -> np.ndarray:
    """Every observation of one episode driven with a constant ``action``, stacked."""
    obs, _ = env.reset(seed=seed)
    seen, done = [obs], False
    while not done:
        obs, _, terminated, truncated, _ = env.step(action)
        seen.append(obs)
        done = terminated or truncated
    return np.stack(seen)


@pytest.mark.parametrize(
    "sensor",
    [
        {"type": "kinematics", "position_noise_m": 0.0},
        {"type": "lidar", "beams": 16, "range_m": 40.0},
        {"type": "occupancy_grid"},
    ],
    ids=["noise-free kinematics", "lidar", "occupancy grid"],
)
def test_observations_lie_in_the_box_on_real_episodes(sensor):
    """Highway episodes (IDLE throughout) read with each sensor: every observation is in the Box."""
    from drive_il.config import Scenario

    base = load_scenario("highway")
    scenario = Scenario.model_validate({**base.model_dump(mode="json"), "sensor": sensor})
    env = drive_il.envs.DriveILEnv(scenario)
    space = env.observation_space
    observations = _drive(env, 200002, 1)
    env.close()
    assert np.isfinite(space.high).any() and all(space.contains(o) for o in observations)
    # some finite bound is reached, not just respected: presence flags of 1, empty lidar beams at range_m
    assert (observations.max(axis=0) == space.high).any()


def test_the_lane_camera_s_box_holds_its_episode_and_its_noisy_readings_are_unbounded():
    env = gym.make("drive_il/lane-keeping")
    space = env.observation_space
    observations = _drive(env, 200003, np.zeros(1, np.float32))
    env.close()
    assert all(space.contains(o) for o in observations)
    assert not np.isfinite(space.high[:2]).any()  # Gaussian noise on offset and heading error: no bound


def test_the_kinematics_box_bounds_presence_heading_and_lane_counts():
    from drive_il.sensors.bounds import feature_bounds
    from drive_il.sensors.kinematics import KinematicsSensor

    b = feature_bounds(KinematicsSensor().spec)  # default noise: positions and velocities unbounded
    assert b.low.shape == (6, 5) and b.low[0, 0] == 0 and b.high[0, 0] == np.inf
    assert b.high[0, 3] == np.float32(np.pi) and b.low[0, 3] == -np.float32(np.pi)
    assert (b.low[1:, 0] == 0).all() and (b.high[1:, 0] == 1).all()
    assert not np.isfinite(b.high[1:, 1:]).any()
