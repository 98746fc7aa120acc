"""The privileged expert as a policy that SB3 and imitation roll out.

SB3's :func:`~stable_baselines3.common.evaluation.evaluate_policy` and imitation's roll-out helpers
call ``predict(observations, state, episode_start, deterministic)`` on a batch of observations from
a vector env. The expert does not drive from those observations: it plans on each sub-environment's
privileged world, which only the environment holds, so this policy reads the action each
:class:`~drive_il.envs.env.DriveILEnv` (made with ``expert_labels=True``) planned for its current
state (:attr:`~drive_il.envs.env.DriveILEnv.expert_action`) and ignores the observations' values.
That is the expert an outside learner imitates (``info["expert_action"]``), not a copy of it.

The vector env only needs SB3's ``get_attr`` (``DummyVecEnv``, ``SubprocVecEnv``), so nothing here
imports SB3.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np


class AttributeVecEnv(Protocol):
    """What SB3's vector envs offer: one attribute read from every sub-environment."""

    num_envs: int

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]: ...


class ExpertPolicy:
    """SB3's ``PolicyPredictor`` (and imitation's policy callable) over a vector env of ``DriveILEnv``."""

    def __init__(self, venv: AttributeVecEnv) -> None:
        self.venv = venv

    def predict(
        self,
        observation: np.ndarray,
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """``(actions, state)``: one expert action per sub-environment, shaped as the action space's batch.

        ``observation`` must be the batch the vector env returned last (its row count is checked), since
        the actions are the ones planned for the sub-environments' current states. The expert is
        deterministic, so ``deterministic`` changes nothing; there is no recurrent ``state``.
        """
        rows = len(observation)
        if rows != self.venv.num_envs:
            raise ValueError(f"ExpertPolicy: {rows} observations for {self.venv.num_envs} environments")
        actions = np.stack([np.asarray(a) for a in self.venv.get_attr("expert_action")])
        return actions, state

    def __call__(
        self,
        observation: np.ndarray,
        state: tuple[np.ndarray, ...] | None,
        episode_start: np.ndarray | None,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """imitation's policy-callable form, ``(observations, states, episode_starts) -> (actions, states)``."""
        return self.predict(observation, state, episode_start)
