"""Build the student sensor a scenario's ``sensor:`` section describes."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from drive_il.config import SensorConfig, SensorKind
from drive_il.sensors.base import Sensor
from drive_il.sensors.kinematics import KinematicsSensor
from drive_il.sensors.lane import LaneSensor
from drive_il.sensors.lidar import LidarSensor
from drive_il.sensors.occupancy import OccupancyGridSensor

_SENSORS: dict[SensorKind, Callable[[Any], Sensor]] = {
    SensorKind.KINEMATICS: KinematicsSensor,
    SensorKind.LIDAR: LidarSensor,
    SensorKind.OCCUPANCY_GRID: OccupancyGridSensor,
    SensorKind.LANE: LaneSensor,
}


def make_sensor(config: SensorConfig) -> Sensor:
    """A fresh sensor for ``config``, chosen by ``config.type``; call its ``reset(rng)`` before use."""
    kind = getattr(config, "type", None)
    if kind not in _SENSORS:
        raise TypeError(f"no sensor for {type(config).__name__} with type {kind!r}")
    return _SENSORS[kind](config)
