"""The gymnasium spaces of a scenario: shared by the environment and the dataset exports, so a Minari
dataset's spaces are the environment's."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from drive_il.config import ActionConfig, ActionSpace
from drive_il.sensors.bounds import feature_bounds
from drive_il.sensors.spec import FeatureSpec
from drive_il.sim.actions import MetaAction


def observation_space(spec: FeatureSpec) -> gym.spaces.Box:
    """The sensor's array as a float32 ``Box`` with the bounds it guarantees (:func:`feature_bounds`)."""
    bounds = feature_bounds(spec)
    return gym.spaces.Box(bounds.low, bounds.high, dtype=np.float32)


def action_space(action: ActionConfig) -> tuple[gym.spaces.Space, slice]:
    """``(space, kept)``: ``Discrete(5)`` meta-actions, or a ``Box`` of acceleration [m/s^2] and steering [rad].

    ``kept`` selects the Box's columns from drive-il's ``(acceleration, steering)`` pair: steering alone
    where the scenario steers only (``action.longitudinal`` false).
    """
    if action.space is ActionSpace.DISCRETE_META:
        return gym.spaces.Discrete(len(MetaAction)), slice(0, 2)
    lows, highs = (np.asarray(b) for b in action.bounds)
    kept = slice(0, 2) if action.longitudinal else slice(1, 2)
    return gym.spaces.Box(np.float32(lows[kept]), np.float32(highs[kept]), dtype=np.float32), kept
