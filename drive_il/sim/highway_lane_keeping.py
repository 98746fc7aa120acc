"""Lane keeping on a curvy road: highway-env's ``lane-keeping-v0`` with a start drawn from the seed.

The lecture's recoverable regime (the ALVINN setting): one car, continuous steering, a sine
road, no traffic. A mistake puts the car off the centre line, and steering back recovers it,
so the cost of an error is bounded by how far the car drifts before it recovers. highway-env's
environment always starts the same way (the seed only draws its observation noise, which
drive-il's sensors do not use), so every episode would be the same; this subclass draws the
start from the environment's seeded generator:

- arc length along the sine lane uniform in [0, :data:`START_SPAN_M`] [m];
- lateral offset uniform in +-:data:`START_OFFSET_M` [m];
- heading error uniform in +-:data:`START_HEADING_RAD` [rad] from the lane's heading;

and the lane is :data:`LANE_WIDTH_M` wide (highway-env's is 10 m), so that the reward
``1 - (lateral / width)**2`` (unchanged) tells a good driver from a poor one. Everything else
(the sine lane's shape, the dynamic bicycle model, 8.3 m/s held constant, steering only) is
highway-env's own.
"""

from __future__ import annotations

import numpy as np
from gymnasium.envs.registration import register, registry
from highway_env.envs.common.abstract import AbstractEnv
from highway_env.envs.lane_keeping_env import LaneKeepingEnv
from highway_env.road.lane import LineType, SineLane
from highway_env.road.road import Road, RoadNetwork

ENV_ID = "drive-il-lane-keeping-v0"
LANE_WIDTH_M = 4.0
START_SPAN_M = 100.0
START_OFFSET_M = 1.5
START_HEADING_RAD = 0.15
SPEED_MPS = 8.3
"""highway-env's lane-keeping speed [m/s]."""


class RandomStartLaneKeepingEnv(LaneKeepingEnv):
    """``lane-keeping-v0`` on a 4 m sine lane, starting where the seed says (module docstring)."""

    def __init__(self, config: dict | None = None, render_mode: str | None = None) -> None:
        # highway-env 1.12.1's LaneKeepingEnv takes no render_mode; the abstract env does
        self.lane, self.lanes, self.trajectory, self.interval_trajectory, self.lpv = None, [], [], [], None
        AbstractEnv.__init__(self, config, render_mode)

    def step(self, action: np.ndarray | None):
        """LaneKeepingEnv.step with two fixes to highway-env 1.12.1: the clock advances (as
        AbstractEnv.step's does; without it no time limit is ever reached), and a None action (the
        autopilot: the vehicle drives itself) is not handed to the action type. The road is one
        lane (no lane switching), and there is no LPV model to step."""
        self.time += 1 / self.config["policy_frequency"]
        if action is not None:
            self.action_type.act(action)
        obs = self.observation_type.observe()
        self._simulate()
        return obs, self._reward(action), self._is_terminated(), self._is_truncated(), {}

    def store_data(self) -> None:
        """Nothing: highway-env keeps the bicycle state for its LPV interval plots, which drive-il does not
        draw, and reads ``vehicle.state`` that the autopilot's IDM vehicle does not have."""

    def _make_road(self) -> None:
        net = RoadNetwork()
        lane = SineLane(
            [0, 0],
            [1000, 0],
            amplitude=5,
            pulsation=2 * np.pi / 100,
            phase=0,
            width=LANE_WIDTH_M,
            line_types=[LineType.STRIPED, LineType.STRIPED],
        )
        net.add_lane("a", "b", lane)
        self.lanes = []
        self.lane = lane
        self.road = Road(
            network=net, np_random=self.np_random, record_history=self.config["show_trajectories"]
        )

    def _make_vehicles(self) -> None:
        rng = self.np_random
        s = float(rng.uniform(0.0, START_SPAN_M))
        lateral = float(rng.uniform(-START_OFFSET_M, START_OFFSET_M))
        heading = self.lane.heading_at(s) + float(rng.uniform(-START_HEADING_RAD, START_HEADING_RAD))
        ego = self.action_type.vehicle_class(
            self.road, self.lane.position(s, lateral), heading=heading, speed=SPEED_MPS
        )
        self.road.vehicles.append(ego)
        self.vehicle = ego


def register_env() -> None:
    """Register :data:`ENV_ID` with gymnasium (once per process)."""
    if ENV_ID not in registry:
        register(id=ENV_ID, entry_point=f"{__name__}:RandomStartLaneKeepingEnv")
