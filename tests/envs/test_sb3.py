"""Stable-Baselines3 on the environment: PPO trains on it, and the expert rolls out as an SB3 policy."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import drive_il.envs  # noqa: F401  (registers drive_il/<scenario>)
from drive_il.envs.expert_policy import ExpertPolicy
from drive_il.experts.factory import make_expert
from drive_il.rollout.episode import run_episode
from drive_il.scenarios import load_scenario
from drive_il.sim.factory import make_backend

sb3 = pytest.importorskip("stable_baselines3", reason="the ecosystem extra (pip install -e '.[ecosystem]')")
from stable_baselines3.common.evaluation import evaluate_policy  # noqa: E402
from stable_baselines3.common.monitor import Monitor  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv  # noqa: E402


@pytest.mark.parametrize("name", ["highway", "lane-keeping"])
def test_the_environment_passes_sb3_s_checker(name):
    """SB3's own checker (spaces, dtypes, reset and step contracts); its advice (flatten, normalise) only warns."""
    from stable_baselines3.common.env_checker import check_env

    env = gym.make(f"drive_il/{name}", expert_labels=True)
    check_env(env.unwrapped, warn=False)
    env.close()


def test_ppo_trains_on_the_lane_keeping_environment_for_a_few_thousand_steps():
    """Two vector envs, 2,048 steps: PPO's loop, rollout buffer and updates run on drive-il's spaces."""
    venv = DummyVecEnv([lambda: Monitor(gym.make("drive_il/lane-keeping")) for _ in range(2)])
    venv.seed(200010)
    model = sb3.PPO("MlpPolicy", venv, n_steps=256, batch_size=128, n_epochs=2, seed=0, device="cpu")
    before = [p.detach().clone() for p in model.policy.parameters()]
    model.learn(total_timesteps=2048)
    assert model.num_timesteps >= 2048
    assert any(
        not np.array_equal(a.numpy(), b.detach().numpy())
        for a, b in zip(before, model.policy.parameters(), strict=True)
    )
    action, _ = model.predict(venv.reset(), deterministic=True)
    assert action.shape == (2, 1) and venv.action_space.contains(action[0])
    venv.close()


def test_the_expert_as_an_sb3_policy_drives_the_roll_out_loop_s_episode():
    """evaluate_policy with the ExpertPolicy: the return and length of the expert's own episode on that seed."""
    seed = 200004
    scenario = load_scenario("highway")
    with make_backend(scenario) as backend:
        record = run_episode(backend, scenario, make_expert(scenario), seed)
    venv = DummyVecEnv([lambda: Monitor(gym.make("drive_il/highway", expert_labels=True))])
    venv.seed(seed)
    returns, lengths = evaluate_policy(
        ExpertPolicy(venv), venv, n_eval_episodes=1, return_episode_rewards=True
    )
    venv.close()
    assert lengths == [record.steps]
    assert returns[0] == pytest.approx(float(record.reward.sum()), rel=1e-6)


def test_the_expert_policy_refuses_observations_of_another_batch():
    venv = DummyVecEnv([lambda: gym.make("drive_il/lane-keeping", expert_labels=True)])
    obs = venv.reset()
    actions, state = ExpertPolicy(venv)(obs, None, np.ones(1, bool))
    assert actions.shape == (1, 1) and state is None and venv.action_space.contains(actions[0])
    with pytest.raises(ValueError, match="2 observations for 1"):
        ExpertPolicy(venv).predict(np.concatenate([obs, obs]))
    venv.close()
