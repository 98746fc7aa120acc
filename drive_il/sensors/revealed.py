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
- their positions get the sensor's Gaussian ``position_noise_m`` along and across their lane (their
  lane coordinates with it), their speeds ``velocity_noise_mps``; headings and lanes stay exact (the
  sensor's lateral velocity tells a lane change, and 0.5 m of noise rarely moves a car across a 4 m lane);
- their intentions are unknown: target lane their own, target speed unknown, IDM desired speed their
  measured speed, the other IDM/MOBIL parameters the mean of the world's other vehicles (a population
  prior: the same for every car), routes unknown, and never a crashed flag;
- the ego keeps its own state and route, exactly: its plan is its own.

What it still knows that the student does not, so that its figures are a bound of its kind and not the
student's exact information: the ego's own speed and lateral offset without noise, other cars' headings,
lengths and widths, the whole lane map (the student gets the lanes to either side), and, in the tracker,
which car is which (true ids, where the student's tracker must associate detections).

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
"""Every limit of the student's sensor, and its tracker: what the student knows of the other cars."""


def reveal(
    world: World, sensor: KinematicsSensorConfig, rng: np.random.Generator, *, what: Reveal = STUDENTS_VIEW
) -> World:
    """``world`` cut down to what ``sensor`` reports of it (module docstring): the ego, then the reported
    vehicles nearest first.

    Random draws, the same whatever ``what`` says (so that lifting one limit leaves the others' draws, this
    decision's and the next ones', as they were): one uniform per other vehicle (dropout), then three normals
    per vehicle (along its lane, across it, speed), used by the vehicles reported.
    """
    v = world.vehicles
    offsets_m, _ = others_in_ego_frame(world)
    visible = rng.random(len(offsets_m)) >= (sensor.dropout if what.dropout else 0.0)
    normals = rng.standard_normal((len(v), 3))
    count, range_m = (sensor.vehicles, sensor.range_m) if what.nearest else (len(offsets_m), np.inf)
    chosen = nearest_visible(np.hypot(offsets_m[:, 0], offsets_m[:, 1]), visible, range_m, count)
    rows = np.concatenate([[EGO_INDEX], 1 + chosen]).astype(np.int64)
    scale = np.array([sensor.position_noise_m, sensor.position_noise_m, sensor.velocity_noise_mps])
    noise = normals[rows] * (scale if what.noise else 0.0)
    noise[EGO_INDEX] = 0.0  # the ego's own state is its odometry (the student's is noisy: module docstring)
    seen = v.take(rows)
    along, across = noise[:, 0], noise[:, 1]
    heading = seen.lane_heading_rad  # noise along and across each car's own lane, in the world frame too
    shift = np.stack([along * np.cos(heading) - across * np.sin(heading),
                      along * np.sin(heading) + across * np.cos(heading)], axis=1)  # fmt: skip
    seen = replace(
        seen,
        position_m=seen.position_m + shift,
        lane_longitudinal_m=seen.lane_longitudinal_m + along,
        lateral_offset_m=seen.lateral_offset_m + across,
        speed_mps=seen.speed_mps + noise[:, 2],
    )
    routes = tuple(world.routes[r] for r in rows) if world.routes else ()
    if what.hide_intentions:
        seen = _without_intentions(seen, population=v.idm.take(np.arange(1, len(v))))
        routes = (routes[EGO_INDEX], *(() for _ in rows[1:])) if routes else ()
    return replace(world, vehicles=seen, routes=routes)


def _without_intentions(seen: VehicleStates, *, population: IDMParameters) -> VehicleStates:
    """``seen`` with every other vehicle's intentions unknown (module docstring); the ego's kept.

    The desired speed becomes the measured speed (a car is taken to want the speed it drives), not NaN: the
    prediction's IDM is then whole, braking for a leader included, where NaN would predict no acceleration
    at all. The crashed flag is cleared: the sensor reports none.
    """
    others = np.arange(len(seen)) != EGO_INDEX

    def unknown(name: str, column: np.ndarray) -> np.ndarray:
        if name == "desired_speed_mps":
            return np.where(others, seen.speed_mps, column)
        known = getattr(population, name)
        return np.where(others, float(np.nanmean(known)) if np.isfinite(known).any() else np.nan, column)

    idm = replace(seen.idm, **{f.name: unknown(f.name, getattr(seen.idm, f.name)) for f in fields(seen.idm)})
    return replace(
        seen,
        target_lane_id=np.where(others, seen.lane_id, seen.target_lane_id).astype(seen.target_lane_id.dtype),
        target_speed_mps=np.where(others, np.nan, seen.target_speed_mps),
        crashed=np.where(others, False, seen.crashed),
        idm=idm,
    )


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
