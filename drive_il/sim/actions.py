"""Ego actions in the two action spaces every backend supports."""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from drive_il.config import (
    ActionSpace as ActionSpace,  # a scenario's choice: config owns it, sim imports config
)


class MetaAction(enum.IntEnum):
    """The five meta-actions, numbered as highway-env's ``DiscreteMetaAction`` numbers them."""

    LANE_LEFT = 0
    IDLE = 1
    LANE_RIGHT = 2
    FASTER = 3
    SLOWER = 4


@dataclass(frozen=True)
class ContinuousAction:
    """A direct control command.

    Attributes:
        acceleration_mps2: longitudinal acceleration [m/s^2].
        steering_rad: front-wheel steering angle [rad], positive turns towards +y.
    """

    acceleration_mps2: float
    steering_rad: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.acceleration_mps2) and math.isfinite(self.steering_rad)):
            raise ValueError(f"non-finite continuous action {self}")


Action = MetaAction | ContinuousAction
