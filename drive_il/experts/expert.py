"""The privileged planner expert as a policy: it reads the World, plans, and acts.

It never sees the student's observation: :attr:`observes` is ``WORLD``. It
returns actions in the scenario's action space: the first meta-action of the
best plan, or, for continuous control, the acceleration and steering that
track the best plan's target lane and speed. Its :class:`Decision` labels the
state with that action and the chosen plan (predicted ego path, cost breakdown),
so logs and reports can show why it acted.
"""

from __future__ import annotations

import math

import numpy as np

from drive_il.config import (
    DEFAULT_TARGET_SPEEDS_MPS,
    ActionConfig,
    ExpertConfig,
    PlanningFrame,
    Scenario,
    TaskCost,
)
from drive_il.experts.path_planner import PathPlanner
from drive_il.experts.planner import Plan, Planner
from drive_il.policies.base import Observes, Policy
from drive_il.rollout.decision import Decision, Driver, Label
from drive_il.sim.actions import Action, ActionSpace, ContinuousAction
from drive_il.sim.geometry import wrap_angle
from drive_il.sim.world import EGO_INDEX, World

CONTINUOUS_LOW_SPEED_STEP_MPS = 5.0
"""Spacing of the speeds below the cruise range that a continuous-control expert may pick [m/s]."""

KP_LATERAL = 1.0 / 0.6
"""Lateral position gain [1/s] of the continuous tracking controller."""
KP_HEADING = 1.0 / 0.2
"""Heading gain [1/s]."""


def tracking_control(
    world: World, plan: Plan, *, action: ActionConfig, lane_width_m: float, speed_tau_s: float
) -> ContinuousAction:
    """Acceleration and steering that make the ego follow the plan's target lane and speed.

    Longitudinal: first-order tracking of the target speed, the response the planner modelled. Lateral: a cascade (lateral offset to lateral
    speed, to heading, to yaw rate, to a kinematic-bicycle steering angle), the structure
    highway-env's own lane-keeping controller uses, written against the World only.
    """
    v = world.vehicles
    speed = max(float(v.speed_mps[EGO_INDEX]), 0.1)
    length = float(v.length_m[EGO_INDEX])
    accel = (plan.target_speed_mps - speed) / speed_tau_s

    ego_lane = world.lanes[v.lane_id[EGO_INDEX]].index_in_segment
    offset_to_target = float(v.lateral_offset_m[EGO_INDEX]) - (plan.target_lane - ego_lane) * lane_width_m
    lateral_speed = -KP_LATERAL * offset_to_target
    heading_ref = float(v.lane_heading_rad[EGO_INDEX]) + float(
        np.clip(math.asin(float(np.clip(lateral_speed / speed, -1, 1))), -math.pi / 4, math.pi / 4)
    )
    yaw_rate = KP_HEADING * float(wrap_angle(heading_ref - float(v.heading_rad[EGO_INDEX])))
    slip = math.asin(float(np.clip(length / 2 / speed * yaw_rate, -1, 1)))
    steering = math.atan(2 * math.tan(slip))

    return ContinuousAction(
        acceleration_mps2=float(np.clip(accel, *action.acceleration_range_mps2)),
        steering_rad=float(np.clip(steering, *action.steering_range_rad)),
    )


class Expert(Policy):
    """Receding-horizon planner with privileged sensors (see :mod:`drive_il.experts.planner`)."""

    name = "expert"
    observes = Observes.WORLD

    def __init__(
        self,
        *,
        action: ActionConfig,
        config: ExpertConfig,
        decision_dt_s: float,
        cost: TaskCost | None = None,
    ) -> None:
        """``cost``: the scenario's task cost, which the planner minimises (None: the default section)."""
        self.action_config = action
        self.config = config
        planner = PathPlanner if config.frame is PlanningFrame.PATHS else Planner
        self.planner = planner(config=config, decision_dt_s=decision_dt_s, cost=cost)
        speeds = action.target_speeds_mps or DEFAULT_TARGET_SPEEDS_MPS
        self.target_speeds = np.asarray(speeds, dtype=float)
        # Continuous control plans the same manoeuvres, keeps the targets an MDPVehicle would hold
        # itself (see act()), and may also slow below the lowest cruise speed, down to a stop.
        low_speeds = np.arange(0.0, self.target_speeds[0] - 1e-9, CONTINUOUS_LOW_SPEED_STEP_MPS)
        self.speed_grid = np.concatenate([low_speeds, self.target_speeds])
        self._plan: Plan | None = None
        """The plan in force: continuous control tracks it between replans."""
        self._replan_every = max(1, round(self.planner.manoeuvre_s / decision_dt_s))
        self._since_plan = 0

    @classmethod
    def for_scenario(cls, scenario: Scenario) -> Expert:
        return cls(
            action=scenario.action,
            config=scenario.expert,
            decision_dt_s=1.0 / scenario.timing.decision_hz,
            cost=scenario.cost,
        )

    def reset(self, *, seed: int) -> None:
        self._plan = None
        self._since_plan = 0

    def choose(self, observation: World) -> Decision:
        """The action, labelled with itself and the plan behind it (the expert is its own labeler)."""
        if not isinstance(observation, World):
            raise TypeError(f"the expert reads the privileged World, got {type(observation).__name__}")
        world = observation
        if self.action_config.space is ActionSpace.DISCRETE_META:
            self._plan = self.planner.plan(world, target_speeds=self.target_speeds)
            return _labelled(self._plan.sequence[0], self._plan)
        # Plan at the manoeuvre rate and track the held targets in between, as highway-env's
        # MDPVehicle does: replanning every 0.2 s control step would chatter between targets.
        if self._plan is None or self._since_plan >= self._replan_every:
            low, high = self.action_config.acceleration_range_mps2
            self._plan = self.planner.plan(
                world,
                target_speeds=self.speed_grid,
                current_target_speed_mps=None if self._plan is None else self._plan.target_speed_mps,
                current_target_lane=None if self._plan is None else self._plan.target_lane,
                accel_limit_mps2=min(-low, high),
                tail_floor_mps=float(self.target_speeds[0]),
            )
            self._since_plan = 0
        self._since_plan += 1
        lane = world.lanes[world.vehicles.lane_id[EGO_INDEX]]
        control = tracking_control(
            world,
            self._plan,
            action=self.action_config,
            lane_width_m=lane.width_m,
            speed_tau_s=self.config.speed_tau_s,
        )
        return _labelled(control, self._plan)


def _labelled(action: Action, plan: Plan) -> Decision:
    return Decision(action=action, driver=Driver.EXPERT, label=Label(action=action, plan=plan))
