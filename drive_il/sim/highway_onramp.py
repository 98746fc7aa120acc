"""An on-ramp where the ego is the one merging: highway-env's generic merge road, the ego on its ramp.

highway-env's merge environments (``merge-v0/v1``, ``merge-generic-v0/v1``) all start the ego on the
main road and send an IDM vehicle down the ramp. This one keeps their road and rules
(:class:`~highway_env.envs.merge_env.MergeGenericEnv`: the ramp ``j->k``, its converging sine
``k->b``, the acceleration lane ``b->c`` (index ``lanes_count``) ending at an obstacle, the episode
over once the ego is past ``end_position``) and changes only who is where: the ego starts on the
ramp, and the lane beside the acceleration lane carries a stream of traffic timed to be there when
it arrives, with gaps of a second or so, so that merging means choosing a gap (and adjusting speed
for it), not just steering left. Registered as :data:`ENV_ID`.
"""

from __future__ import annotations

import gymnasium as gym
from highway_env import utils
from highway_env.envs.merge_env import ConnectedLaneMergeGenericEnv

ENV_ID = "drive-il/onramp-v0"

EGO_RAMP_M = 40.0
"""Where the ego starts along the ramp ``j->k`` [m], give or take :data:`EGO_JITTER_M`."""
EGO_JITTER_M = 5.0
EGO_SPEED_MPS = 22.0
MAIN_SPEED_MPS = (23.0, 28.0)
"""Range of the main road's speeds [m/s], drawn per vehicle."""
STREAM_GAP_M = (20.0, 42.0)
"""Centre-to-centre spacing of the stream beside the acceleration lane [m] (0.7-1.7 s at 25 m/s)."""
OTHER_GAP_M = (40.0, 90.0)
"""Spacing in the other main-road lanes [m]."""
STREAM_SHARE = 0.7
"""Share of ``vehicles_count`` in the lane beside the acceleration lane."""


class OnRampEnv(ConnectedLaneMergeGenericEnv):
    """The generic merge road with the ego on the ramp and a stream of traffic to merge into."""

    @classmethod
    def default_config(cls) -> dict:
        config = super().default_config()
        config.update({"vehicles_count": 10, "parallel_merge_length": 100})
        return config

    def _rewards(self, action: int) -> dict[str, float]:
        """MergeEnv's terms less its altruistic one, which charges the ramp's vehicles' slowness to the
        main road's ego (here the ego is the one on the ramp, and a target speed of 0 divides by 0)."""
        return {
            "collision_reward": self.vehicle.crashed,
            "right_lane_reward": self.vehicle.lane_index[2] / 1,
            "high_speed_reward": utils.lmap(self.vehicle.speed, self.config["reward_speed_range"], [0, 1]),
            "lane_change_reward": action in [0, 2],
            "merging_speed_reward": 0.0,
        }

    def _make_vehicles(self) -> None:
        road, rng = self.road, self.np_random
        ramp = road.network.get_lane(("j", "k", 0))
        s0 = EGO_RAMP_M + rng.uniform(-EGO_JITTER_M, EGO_JITTER_M)
        ego = self.action_type.vehicle_class(
            road, ramp.position(s0, 0.0), heading=ramp.heading_at(s0), speed=EGO_SPEED_MPS
        )
        road.vehicles.append(ego)
        self.vehicle = ego

        lanes = self.config["lanes_count"]
        count = self.config["vehicles_count"]
        stream = round(STREAM_SHARE * count) if lanes > 1 else count
        end = self.config["before_merge_length"] + self.config["converge_merge_length"]
        end += self.config["parallel_merge_length"]
        other_type = utils.class_from_path(self.config["other_vehicles_type"])
        for lane_id, n, gaps in ((lanes - 1, stream, STREAM_GAP_M), (None, count - stream, OTHER_GAP_M)):
            x = rng.uniform(0.0, 10.0)
            for _ in range(n):
                if x > end:
                    break
                lane_index = lane_id if lane_id is not None else int(rng.integers(max(lanes - 1, 1)))
                lane = road.network.get_lane(("a", "b", lane_index))
                speed = rng.uniform(*MAIN_SPEED_MPS)
                road.vehicles.append(other_type(road, lane.position(x, 0.0), speed=speed))
                x += rng.uniform(*gaps)


if ENV_ID not in gym.registry:
    gym.register(id=ENV_ID, entry_point=f"{__name__}:OnRampEnv")
