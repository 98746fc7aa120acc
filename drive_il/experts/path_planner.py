"""The receding-horizon planner in the paths frame (``expert.frame: paths``).

The same decision as :class:`~drive_il.experts.planner.Planner` (the same meta-action candidates,
cost terms, weights and :class:`~drive_il.experts.planner.Plan`), predicted and scored where the
vehicles really drive:

1. every vehicle on its own lane chain (:mod:`.path_scene`, :mod:`.paths`);
2. candidate egos along the ego's route chain, lane changes as offsets to the neighbour lane;
3. the traffic rolled out along its chains with IDM, leaders on shared lanes, and highway-env's
   right of way where the scenario's road regulates it (:mod:`.path_prediction`);
4. contact between oriented boxes in the world frame (:mod:`.boxes`), headway along the chain;
5. the cheapest candidate's first action, its world-frame path and the cost breakdown.
"""

from __future__ import annotations

import numpy as np

from drive_il.config import ExpertConfig
from drive_il.experts.boxes import contacts
from drive_il.experts.costs import CostTerms, _unit
from drive_il.experts.path_prediction import EgoPaths, PathTraffic, settle_crashes, simulate_paths
from drive_il.experts.path_scene import PathScene, path_scene
from drive_il.experts.planner import ACCEL_LIMIT_MPS2, Plan, Planner, lane_changes
from drive_il.sim.world import EGO_INDEX, World

REVERSE_SPREAD = 1.0
"""Lateral margin added per metre a vehicle is predicted to reverse: highway-env's lane-keeping
controller is unstable backwards (its heading command divides by the speed), so a reversing vehicle
swerves off its lane into whatever waits beside it. 1.0 against 0.5 on intersection validation seeds
200000-200069: 9 against 11 collisions in 70 episodes (equal on 200030-200069)."""
LOOK_SLACK_MPS = 5.0
"""Speed added to the fastest vehicle's when sizing the chains' look-ahead [m/s]."""


class PathPlanner(Planner):
    """:class:`Planner`'s decision, predicted along lane chains; stateless like it."""

    def plan(
        self,
        world: World,
        *,
        target_speeds: np.ndarray,
        current_target_speed_mps: float | None = None,
        current_target_lane: int | None = None,
        accel_limit_mps2: float = ACCEL_LIMIT_MPS2,
        tail_floor_mps: float | None = None,
    ) -> Plan:
        """The best meta-action sequence; its first action is the decision (see :meth:`Planner.plan`)."""
        budget = self.config.budget
        speeds = np.concatenate(
            [world.vehicles.speed_mps, world.vehicles.idm.desired_speed_mps, target_speeds]
        )
        top = float(np.max(speeds[np.isfinite(speeds)], initial=0.0))
        scene = path_scene(world, look_m=(top + LOOK_SLACK_MPS) * budget.horizon_s)
        current, lane = self._targets_now(
            world,
            target_speeds,
            ego_speed_mps=scene.ego_v_mps,
            own_lane=scene.ego_lane_index,
            lanes=scene.lanes,
            current_target_speed_mps=current_target_speed_mps,
            current_target_lane=current_target_lane,
        )
        controller = self._controller(
            scene,
            target_speeds=target_speeds,
            current=current,
            lane=lane,
            accel_limit_mps2=accel_limit_mps2,
            tail_floor_mps=tail_floor_mps,
        )
        ego, traffic = simulate_paths(
            scene,
            controller,
            steps=budget.steps,
            dt_s=budget.step_s,
            lateral_tau_s=self.config.lateral_tau_s,
            band_m=0.5 * scene.lane_width_m + self.config.lane_band_margin_m,
            right_of_way=self.config.right_of_way,
        )
        traffic = settle_crashes(traffic, scene.length_m[1:], scene.width_m[1:])
        terms = path_cost_terms(
            scene,
            ego,
            traffic,
            desired_speed_mps=self._desired_speed(target_speeds),
            config=self.config,
            lane_changes=lane_changes(lane, ego.lane),
        )
        return self._best(
            terms,
            controller.rows,
            path_of=lambda r: ego.position_m[r].copy(),
            v_mps=ego.v_mps,
            lane=ego.lane,
            v_target_mps=ego.v_target_mps,
            accel_mps2=ego.accel_mps2,
        )


def path_cost_terms(
    scene: PathScene,
    ego: EgoPaths,
    traffic: PathTraffic,
    *,
    desired_speed_mps: float,
    config: ExpertConfig,
    lane_changes: np.ndarray,
) -> CostTerms:
    """Score every row with :class:`CostTerms`' terms, normalised as in :func:`.costs.cost_terms`.

    Collision: the ego's box against every other's at its own heading, the other's inflated by
    the collision margins, which grow with the distance it is predicted to travel, and sideways
    with the distance it is predicted to reverse (:data:`REVERSE_SPREAD`). Headway and
    rear headway: bumper gaps along the ego's chain. Lane end: 0 (a chain ends where the route
    does, not where a lane must be left).
    """
    rows, steps = ego.s_m.shape
    collision = np.zeros(rows)
    if scene.count:
        travelled = np.abs(traffic.s_m - traffic.s_m[:, :1])
        margin_long = config.collision_margin_m[0] + config.margin_growth[0] * travelled
        reversed_m = np.cumsum(
            np.maximum(-np.diff(traffic.s_m, axis=1, prepend=traffic.s_m[:, :1]), 0.0), axis=1
        )
        margin_lat = (
            config.collision_margin_m[1] + config.margin_growth[1] * travelled + REVERSE_SPREAD * reversed_m
        )
        half_other = np.stack(
            [0.5 * scene.length_m[1:] + margin_long, 0.5 * scene.width_m[1:] + margin_lat], axis=-1
        )
        half_ego = 0.5 * np.array([scene.length_m[EGO_INDEX], scene.width_m[EGO_INDEX]])
        hit = contacts(
            ego.position_m[:, :, None, :],
            ego.heading_rad[:, :, None],
            np.broadcast_to(half_ego, half_other.shape),
            traffic.position_m,
            traffic.heading_rad,
            half_other,
        ).any(axis=2)
        first = np.where(hit.any(axis=1), hit.argmax(axis=1), steps)
        collision = np.where(first < steps, 1.0 + (steps - first) / steps, 0.0)

    required = config.min_gap_m + ego.v_mps * config.safe_time_headway_s
    short = _unit((required - ego.lead_gap_m) / np.maximum(required, 1e-6))
    headway = (short**2).mean(axis=1)
    required_rear = (
        config.min_gap_m + np.maximum(ego.rear_v_mps - ego.v_mps, 0.0) * 2.0 * config.safe_time_headway_s
    )
    rear_short = _unit((required_rear - ego.rear_gap_m) / np.maximum(required_rear, 1e-6))
    rear_headway = (np.where(np.isfinite(ego.rear_gap_m), rear_short, 0.0) ** 2).mean(axis=1)

    speed = (np.maximum(desired_speed_mps - ego.v_mps, 0.0) / desired_speed_mps).mean(axis=1)
    right_lane = np.zeros(rows)
    if scene.lanes > 1:
        index = scene.ego_lane_index + ego.d_m / scene.lane_width_m
        right_lane = (((scene.lanes - 1) - index) / (scene.lanes - 1)).clip(0, 1).mean(axis=1)
    comfort = (ego.accel_mps2**2).mean(axis=1) / 9.0
    return CostTerms(
        collision=collision,
        headway=headway,
        rear_headway=rear_headway,
        speed=speed,
        right_lane=right_lane,
        lane_change=lane_changes.astype(float),
        comfort=comfort,
        lane_end=np.zeros(rows),
    )
