"""The privileged lane-keeping expert: pure pursuit on the exact centre line.

The lane-keeping scenario's expert sees what the student's lane camera cannot: every point of
the lane ahead, exactly, and the car's true offset and heading. It steers towards the centre-line
point :data:`LOOKAHEAD_S` seconds ahead (at least :data:`MIN_LOOKAHEAD_M`), with the kinematic
bicycle's pure-pursuit law ``delta = atan(2 L sin(alpha) / L_d)`` (``alpha`` the bearing of the
point from the car's heading, ``L`` the car's length as its wheelbase, ``L_d`` the distance to
the point). It needs no traffic model: the road is empty; the student's realizability gap is
what its short, noisy preview misses of the bends ahead.
"""

from __future__ import annotations

import math

import numpy as np

from drive_il.config import ActionConfig, Scenario
from drive_il.policies.base import Observes, Policy
from drive_il.rollout.decision import Decision, Driver, Label
from drive_il.sim.actions import ContinuousAction
from drive_il.sim.geometry import wrap_angle
from drive_il.sim.lane_geometry import point_and_heading
from drive_il.sim.world import EGO_INDEX, World

LOOKAHEAD_S = 0.9
"""Pure-pursuit look-ahead as time at the current speed [s]."""
MIN_LOOKAHEAD_M = 5.0
"""Shortest look-ahead distance [m]."""


def pursuit_steering(world: World, *, lookahead_s: float = LOOKAHEAD_S) -> float:
    """The pure-pursuit steering angle [rad] towards the ego lane's centre line ahead (module docstring)."""
    v = world.vehicles
    lane = world.lanes[int(v.lane_id[EGO_INDEX])]
    distance = max(MIN_LOOKAHEAD_M, lookahead_s * float(v.speed_mps[EGO_INDEX]))
    target, _ = point_and_heading(world.lanes, lane, float(v.lane_longitudinal_m[EGO_INDEX]) + distance)
    offset = target - v.position_m[EGO_INDEX]
    alpha = float(wrap_angle(math.atan2(offset[1], offset[0]) - float(v.heading_rad[EGO_INDEX])))
    reach = max(float(np.hypot(*offset)), 1e-3)
    return math.atan(2.0 * float(v.length_m[EGO_INDEX]) * math.sin(alpha) / reach)


class LaneKeepingExpert(Policy):
    """Steers by :func:`pursuit_steering` on the privileged World; the simulator holds the speed."""

    name = "expert"
    observes = Observes.WORLD

    def __init__(self, *, action: ActionConfig) -> None:
        self.action_config = action

    @classmethod
    def for_scenario(cls, scenario: Scenario) -> LaneKeepingExpert:
        return cls(action=scenario.action)

    def choose(self, observation: World) -> Decision:
        if not isinstance(observation, World):
            raise TypeError(f"the expert reads the privileged World, got {type(observation).__name__}")
        low, high = self.action_config.steering_range_rad
        action = ContinuousAction(0.0, float(np.clip(pursuit_steering(observation), low, high)))
        return Decision(action=action, driver=Driver.EXPERT, label=Label(action=action))
