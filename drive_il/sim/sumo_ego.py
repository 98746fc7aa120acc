"""The externally driven ego on SUMO: a kinematic bicycle the backend integrates and places with moveToXY.

SUMO's own lane-change model moves vehicles sideways in one step, which neither
action space can express. So when a policy drives, the ego's true state
(centre, heading, speed; World frame) lives here, is integrated every SUMO step
with the same kinematic bicycle highway-env uses, and is written into SUMO
(``moveToXY`` plus ``setSpeed`` with every safety check off), where the other
vehicles see and react to it. Meta-actions run highway-env's MDPVehicle
controllers on top (first-order speed tracking, a lateral/heading cascade to the
target lane's centre line), so the expert's ego model fits both simulators.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drive_il.sim.actions import ContinuousAction, MetaAction

TAU_ACC_S = 0.6
TAU_HEADING_S = 0.2
TAU_LATERAL_S = 0.6
TAU_PURSUIT_S = 0.5 * TAU_HEADING_S
MAX_STEERING_RAD = math.pi / 3
"""highway-env's ControlledVehicle gains, so a meta-action means the same on both backends."""


@dataclass
class EgoState:
    """The ego's state in the World frame: centre [m], heading [rad], speed [m/s]."""

    x_m: float
    y_m: float
    heading_rad: float
    speed_mps: float

    def advance(self, *, accel_mps2: float, steering_rad: float, length_m: float, dt_s: float) -> None:
        """One kinematic-bicycle step (highway-env's ``Vehicle.step``), speed kept non-negative."""
        beta = math.atan(0.5 * math.tan(steering_rad))
        v = self.speed_mps
        self.x_m += v * math.cos(self.heading_rad + beta) * dt_s
        self.y_m += v * math.sin(self.heading_rad + beta) * dt_s
        self.heading_rad += v * math.sin(beta) / (length_m / 2.0) * dt_s
        self.speed_mps = max(0.0, v + accel_mps2 * dt_s)

    def front_m(self, length_m: float) -> tuple[float, float]:
        """Front-bumper centre, SUMO's reference point for a vehicle."""
        half = 0.5 * length_m
        return self.x_m + half * math.cos(self.heading_rad), self.y_m + half * math.sin(self.heading_rad)


@dataclass
class MetaTargets:
    """What a meta-action driven ego tracks: a lane index in its segment and a speed from the grid."""

    lane_index: int
    speed_index: int
    speeds_mps: tuple[float, ...]

    @property
    def speed_mps(self) -> float:
        return self.speeds_mps[self.speed_index]

    def apply(self, action: MetaAction, *, lanes: int | None) -> None:
        """highway-env's DiscreteMetaAction semantics (LANE_LEFT lowers the index, clipped to the road).

        ``lanes`` None: the ego is inside a junction, where a lane action keeps the target it has.
        """
        if lanes is None and action in (MetaAction.LANE_LEFT, MetaAction.LANE_RIGHT):
            return
        if action is MetaAction.FASTER:
            self.speed_index = min(self.speed_index + 1, len(self.speeds_mps) - 1)
        elif action is MetaAction.SLOWER:
            self.speed_index = max(self.speed_index - 1, 0)
        elif action is MetaAction.LANE_LEFT:
            self.lane_index = max(self.lane_index - 1, 0)
        elif action is MetaAction.LANE_RIGHT:
            self.lane_index = min(self.lane_index + 1, lanes - 1)


def _clip(value: float, low: float, high: float) -> float:
    """Scalar clip (numpy's costs microseconds per call, and this runs every SUMO step)."""
    return min(max(float(value), low), high)


def nearest_speed_index(speed_mps: float, speeds_mps: tuple[float, ...]) -> int:
    return int(np.argmin(np.abs(np.asarray(speeds_mps) - speed_mps)))


def track(
    ego: EgoState,
    *,
    target_speed_mps: float,
    lateral_to_target_m: float,
    target_heading_rad: float,
    length_m: float,
    accel_range_mps2: tuple[float, float],
) -> ContinuousAction:
    """Acceleration and steering of highway-env's speed and steering controllers.

    ``lateral_to_target_m`` is the ego's offset from the target lane's centre line (frame +y
    positive) and ``target_heading_rad`` that lane's heading a pursuit distance ahead.
    """
    accel = _clip((target_speed_mps - ego.speed_mps) / TAU_ACC_S, *accel_range_mps2)
    speed = max(ego.speed_mps, 1e-3)
    lateral_speed = -lateral_to_target_m / TAU_LATERAL_S
    heading_command = math.asin(_clip(lateral_speed / speed, -1.0, 1.0))
    heading_ref = target_heading_rad + _clip(heading_command, -math.pi / 4, math.pi / 4)
    error = (heading_ref - ego.heading_rad + math.pi) % (2 * math.pi) - math.pi
    yaw_rate = error / TAU_HEADING_S
    slip = math.asin(_clip(length_m / 2 / speed * yaw_rate, -1.0, 1.0))
    steering = _clip(math.atan(2 * math.tan(slip)), -MAX_STEERING_RAD, MAX_STEERING_RAD)
    return ContinuousAction(accel, steering)


def boxes_overlap(
    centre_a: np.ndarray,
    heading_a: float,
    size_a: tuple[float, float],
    centres: np.ndarray,
    headings: np.ndarray,
    sizes: np.ndarray,
) -> np.ndarray:
    """Which of the boxes ``(centres, headings, sizes=(length, width))`` overlap box a (separating axes)."""
    if centres.shape[0] == 0:
        return np.zeros(0, bool)
    axes_a = np.array(
        [[math.cos(heading_a), math.sin(heading_a)], [-math.sin(heading_a), math.cos(heading_a)]]
    )
    axes_b = np.stack(
        [
            np.stack([np.cos(headings), np.sin(headings)], 1),
            np.stack([-np.sin(headings), np.cos(headings)], 1),
        ],
        1,
    )  # (N, 2, 2)
    half_a = 0.5 * np.asarray(size_a)
    half_b = 0.5 * sizes  # (N, 2)
    d = centres - centre_a  # (N, 2)
    separated = np.zeros(centres.shape[0], bool)
    for axis in (*axes_a, *np.moveaxis(axes_b, 1, 0)):
        axis = np.broadcast_to(axis, d.shape)
        reach_a = np.abs(axes_a @ axis.T).T @ half_a
        reach_b = np.abs(np.einsum("nkj,nj->nk", axes_b, axis)) * half_b
        separated |= np.abs(np.einsum("nj,nj->n", d, axis)) > reach_a + reach_b.sum(1)
    return ~separated
