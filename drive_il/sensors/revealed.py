"""The world as the student's object-list sensor reveals it: what a planner could know from the student's information.

The expert is not in the student's class because it sees more: every vehicle, exactly, and their
intentions (target lanes and speeds, IDM/MOBIL parameters, routes). :func:`reveal` cuts a privileged
:class:`~drive_il.sim.world.World` down to what :class:`~drive_il.sensors.kinematics.KinematicsSensor`
reports, as a ``World`` again, so that the expert's own planner can drive on it
(:class:`drive_il.experts.on_sensor.ExpertOnSensor`). That measures how much of the expert's quality
rests on its privilege, from the expert's side of the realizability gap; the student's side is a
student trained on a better sensor (README, "What the cheap sensor costs").

What is kept follows the sensor (:class:`Reveal` switches each limit off, to tell them apart):

- each other vehicle is missed with probability ``dropout``, then the ``vehicles`` nearest within
  ``range_m`` (true centre distance) are reported, as the sensor selects its rows;
- their positions get the sensor's Gaussian ``position_noise_m`` on each axis (and their lane
  coordinates with it), their speeds ``velocity_noise_mps``; headings and lanes stay exact (the
  sensor's lateral velocity tells a lane change, and 0.5 m of noise rarely moves a car across a 4 m lane);
- their intentions are unknown: target lane their own, target speed and IDM desired speed NaN (the
  planner's prediction then holds their speed), the other IDM/MOBIL parameters the mean of the
  world's other vehicles (a population prior: the same for every car), routes unknown;
- the ego keeps its own state and route: its odometry and its plan are its own.

A one-frame tracker (:class:`OneFrameTracker`) keeps a vehicle reported at the last decision and
missed now, moved on at its reported velocity, as the student's ``tracked_lane_slots`` do.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np

from drive_il.config import KinematicsSensorConfig
from drive_il.sensors.base import others_in_ego_frame
from drive_il.sensors.kinematics import nearest_visible
from drive_il.sim.world import EGO_INDEX, IDMParameters, VehicleStates, World


@dataclass(frozen=True)
class Reveal:
    """Which of the student sensor's limits :func:`reveal` applies (all True: the student's information)."""

    noise: bool = True
    """The sensor's position and speed noise."""
    dropout: bool = True
    """Missed detections, each vehicle with probability ``dropout`` every decision."""
    nearest: bool = True
    """Only the K nearest within ``range_m``; False: every vehicle on the road."""
    hide_intentions: bool = True
    """Other vehicles' target lanes and speeds, IDM/MOBIL parameters and routes unknown."""
    track: bool = True
    """A one-frame tracker coasts a vehicle missed now that was reported at the last decision."""


STUDENTS_VIEW = Reveal()
"""Every limit of the student's sensor, and its tracker: what the student knows."""


def reveal(
    world: World, sensor: KinematicsSensorConfig, rng: np.random.Generator, *, what: Reveal = STUDENTS_VIEW
) -> World:
    """``world`` cut down to what ``sensor`` reports of it (module docstring): the ego, then the reported
    vehicles nearest first.

    Random draws, always made in this order whatever ``what`` says (so that switching one limit off
    leaves the others' draws as they were): one uniform per other vehicle (dropout), then
    ``(1 + K', 2)`` normals for positions and ``1 + K'`` for speeds, K' the vehicles reported.
    """
    v = world.vehicles
    offsets_m, _ = others_in_ego_frame(world)
    visible = rng.random(len(offsets_m)) >= (sensor.dropout if what.dropout else 0.0)
    count, range_m = (sensor.vehicles, sensor.range_m) if what.nearest else (len(offsets_m), np.inf)
    chosen = nearest_visible(np.hypot(offsets_m[:, 0], offsets_m[:, 1]), visible, range_m, count)
    rows = np.concatenate([[EGO_INDEX], 1 + chosen]).astype(np.int64)
    position_noise = rng.standard_normal((len(rows), 2)) * (sensor.position_noise_m if what.noise else 0.0)
    speed_noise = rng.standard_normal(len(rows)) * (sensor.velocity_noise_mps if what.noise else 0.0)
    position_noise[EGO_INDEX], speed_noise[EGO_INDEX] = 0.0, 0.0  # the ego's own state is its odometry
    seen = v.take(rows)
    seen = replace(
        seen,
        position_m=seen.position_m + position_noise,
        lane_longitudinal_m=seen.lane_longitudinal_m + position_noise[:, 0],
        lateral_offset_m=seen.lateral_offset_m + position_noise[:, 1],
        speed_mps=seen.speed_mps + speed_noise,
    )
    routes = tuple(world.routes[r] for r in rows) if world.routes else ()
    if what.hide_intentions:
        seen = _without_intentions(seen, population=v.idm.take(np.arange(1, len(v))))
        routes = (routes[EGO_INDEX], *(() for _ in rows[1:])) if routes else ()
    return replace(world, vehicles=seen, routes=routes)


def _without_intentions(seen: VehicleStates, *, population: IDMParameters) -> VehicleStates:
    """``seen`` with every other vehicle's intentions unknown (module docstring); the ego's kept."""
    others = np.arange(len(seen)) != EGO_INDEX
    target_lane = np.where(others, seen.lane_id, seen.target_lane_id).astype(seen.target_lane_id.dtype)
    target_speed = np.where(others, np.nan, seen.target_speed_mps)
    idm = {}
    for f in fields(seen.idm):
        known = getattr(population, f.name)
        prior = float(np.nanmean(known)) if np.isfinite(known).any() else np.nan
        unknown = np.nan if f.name == "desired_speed_mps" else prior
        idm[f.name] = np.where(others, unknown, getattr(seen.idm, f.name))
    return replace(seen, target_lane_id=target_lane, target_speed_mps=target_speed, idm=IDMParameters(**idm))


class OneFrameTracker:
    """Keeps, for one decision, a vehicle reported at the last decision and missed now, moved on at constant
    velocity: the memory of the student's ``tracked_lane_slots`` (a vehicle missed twice in a row is lost)."""

    def __init__(self, *, decision_dt_s: float) -> None:
        self.decision_dt_s = decision_dt_s
        self._last: World | None = None

    def reset(self) -> None:
        self._last = None

    def update(self, revealed: World) -> World:
        """``revealed`` plus the last decision's reported vehicles it lacks, coasted; remembers ``revealed``."""
        last, self._last = self._last, revealed
        if last is None:
            return revealed
        missing = np.flatnonzero(~np.isin(last.vehicles.id, revealed.vehicles.id))
        if len(missing) == 0:
            return revealed
        old = last.vehicles.take(missing)
        coasted = replace(
            old,
            position_m=old.position_m + old.velocity_mps * self.decision_dt_s,
            lane_longitudinal_m=old.lane_longitudinal_m + old.speed_mps * self.decision_dt_s,
        )
        routes = revealed.routes + tuple(last.routes[r] for r in missing) if revealed.routes else ()
        return replace(revealed, vehicles=revealed.vehicles.extended(coasted), routes=routes)
