"""Student sensors: the cheap, noisy views of the privileged ``World`` that learned policies see.

Sensors read only :class:`~drive_il.sim.world.World`; none imports a simulator.
"""

from drive_il.sensors.base import Sensor
from drive_il.sensors.factory import make_sensor
from drive_il.sensors.privileged import PrivilegedSensor
from drive_il.sensors.spec import FeatureSpec

__all__ = ["FeatureSpec", "PrivilegedSensor", "Sensor", "make_sensor"]
