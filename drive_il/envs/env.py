"""A drive-il scenario as a gymnasium environment: the student's sensor in, the scenario's actions out.

For the RL and imitation ecosystem (SB3, CleanRL, imitation): the observation is what a drive-il
student sees (the scenario's cheap sensor, seeded as in :func:`~drive_il.rollout.episode.run_episode`,
so an episode here is the episode the roll-out loop drives from the same seed; a ``Box`` with the finite
bounds the sensor guarantees, :func:`~drive_il.sensors.bounds.feature_bounds`), the action is the
scenario's (``Discrete(5)`` meta-actions, or a ``Box`` of physical acceleration [m/s^2] and steering
[rad]; steering only where the scenario steers only), and the reward is the task cost negated
(:mod:`drive_il.learning.cost`: the scenario's ``cost:`` section, the cost the expert minimises and
the reports measure; -1 for the step that collides; highway-env's own reward is ``info["sim_reward"]``).
An episode terminates on a collision or at the task's end and is truncated otherwise (the clock, the end of
the network: :data:`~drive_il.evaluation.records.TERMINAL_OUTCOMES`, as Minari exports say). ``info`` has
the episode's outcome at its end and, with ``expert_labels=True``, the privileged expert's
action for the state (in the action space's layout) and, for meta-actions,
which actions its plan predicts to collide: DAgger from outside drive-il.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from drive_il.config import Scenario
from drive_il.envs.spaces import action_space, observation_space
from drive_il.evaluation.records import TERMINAL_OUTCOMES, Outcome, outcome_of
from drive_il.experts.factory import make_expert
from drive_il.learning.cost import step_rewards
from drive_il.rollout.episode import EgoTrace, sensor_rng
from drive_il.scenarios import load_scenario
from drive_il.sensors import make_sensor
from drive_il.sim.actions import ContinuousAction, MetaAction
from drive_il.sim.factory import make_backend


class DriveILEnv(gym.Env):
    """One scenario's episodes; ``scenario`` is a shipped name, a file path or a :class:`Scenario`."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"]}

    def __init__(self, scenario: str | Path | Scenario = "highway", *, expert_labels: bool = False,
                 render_mode: str | None = None) -> None:  # fmt: skip
        self.scenario = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
        self.render_mode = render_mode
        self._backend = make_backend(self.scenario)
        self._sensor = make_sensor(self.scenario.sensor)
        self._expert = make_expert(self.scenario) if expert_labels else None
        self.observation_space = observation_space(self._sensor.spec)
        self.action_space, self._kept = action_space(self.scenario.action)
        self._world = None
        self._trace = EgoTrace.start()
        self._expert_action: int | np.ndarray | None = None

    @property
    def expert_action(self) -> int | np.ndarray:
        """The expert's action for the current state (``info["expert_action"]``), for policies that
        roll the expert out (:class:`~drive_il.envs.expert_policy.ExpertPolicy`); planned once per state."""
        if self._expert_action is None:
            raise RuntimeError("expert_action needs expert_labels=True and a reset()")
        return self._expert_action

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """An episode from ``seed`` (a scenario seed, as in ``drive-il eval --seed``); without one, a training seed
        drawn from the environment's generator."""
        super().reset(seed=seed)
        if seed is None:
            train = self.scenario.seeds.train
            seed = int(self.np_random.integers(train.start, train.stop))
        self._sensor.reset(sensor_rng(seed))
        if self._expert is not None:
            self._expert.reset(seed=seed)
        self._world = self._backend.reset(int(seed))
        self._trace = EgoTrace.start()  # the episode's ego facts, priced by the task cost
        self._trace.add(self._world)
        return self._sensor.observe(self._world), self._info(seed=int(seed))

    def step(self, action):
        result = self._backend.step(self._to_action(action))
        self._world = result.world
        self._trace.add(result.world)
        outcome = outcome_of(result.events)
        terminated = result.done and outcome in TERMINAL_OUTCOMES
        truncated = result.done and not terminated
        info = self._info(sim_reward=float(result.reward))
        if result.done:
            info["outcome"] = outcome.value
        collided = outcome is Outcome.COLLISION
        reward = float(step_rewards(self._trace, self.scenario, collided=collided)[-1])
        return self._sensor.observe(result.world), reward, terminated, truncated, info

    def render(self):
        return self._backend.render() if self.render_mode == "rgb_array" else None

    def close(self) -> None:
        self._backend.close()

    def _to_action(self, action) -> MetaAction | ContinuousAction:
        if isinstance(self.action_space, gym.spaces.Discrete):
            return MetaAction(int(action))
        a = np.asarray(action, np.float64).reshape(-1)
        if a.shape[0] == 1:
            return ContinuousAction(0.0, float(a[0]))
        return ContinuousAction(float(a[0]), float(a[1]))

    def _info(self, **extra) -> dict[str, Any]:
        info: dict[str, Any] = dict(extra)
        if self._expert is not None and self._world is not None:
            decision = self._expert.choose(self._world)
            label = decision.label.action if decision.label is not None else decision.action
            self._expert_action = int(label) if isinstance(label, MetaAction) else np.asarray(
                [label.acceleration_mps2, label.steering_rad], np.float32)[self._kept]  # fmt: skip
            info["expert_action"] = self._expert_action
            plan = decision.label.plan if decision.label is not None else None
            if plan is not None and plan.action_collides:
                info["expert_action_collides"] = np.asarray(plan.action_collides, bool)
        return info
