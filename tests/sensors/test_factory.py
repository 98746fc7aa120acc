from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from drive_il.config import KinematicsSensorConfig, LidarSensorConfig, OccupancyGridSensorConfig
from drive_il.sensors import PrivilegedSensor, Sensor, make_sensor
from drive_il.sensors.kinematics import KinematicsSensor
from drive_il.sensors.lidar import LidarSensor
from drive_il.sensors.occupancy import OccupancyGridSensor


@pytest.mark.parametrize(
    ("config", "cls"),
    [
        (KinematicsSensorConfig(vehicles=3), KinematicsSensor),
        (LidarSensorConfig(beams=8), LidarSensor),
        (OccupancyGridSensorConfig(cells=(4, 3)), OccupancyGridSensor),
    ],
)
def test_make_sensor_dispatches_on_type(make_world, config, cls):
    sensor = make_sensor(config)
    assert type(sensor) is cls and isinstance(sensor, Sensor)
    assert sensor.config == config
    sensor.reset(np.random.default_rng(0))
    out = sensor.observe(make_world([[0, 0], [8, 1], [-20, -3]], speeds=[20, 22, 18]))
    assert out.dtype == np.float32 and out.shape == sensor.spec.shape


def test_make_sensor_refuses_other_configs():
    with pytest.raises(TypeError, match="no sensor"):
        make_sensor(object())  # type: ignore[arg-type]


def test_privileged_sensor_returns_the_world_itself(make_world):
    world = make_world([[0, 0], [10, 0]])
    sensor = PrivilegedSensor()
    sensor.reset(np.random.default_rng(0))
    assert sensor.observe(world) is world
    with pytest.raises(TypeError):
        sensor.reset(42)  # type: ignore[arg-type]


def test_sensors_never_import_a_simulator():
    code = (
        "import sys, drive_il.sensors, drive_il.sensors.factory;"
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('highway_env', 'gymnasium', 'libsumo'));"
        "print(bad); sys.exit(1 if bad else 0)"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stdout + result.stderr
