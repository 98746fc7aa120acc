"""The student sensor section of a scenario: one typed config per sensor kind, chosen by ``type``."""

from __future__ import annotations

import enum
from typing import Annotated, Literal

from pydantic import Field, field_validator

from drive_il.config_seeds import _Frozen


class SensorKind(enum.StrEnum):
    KINEMATICS = "kinematics"
    LIDAR = "lidar"
    OCCUPANCY_GRID = "occupancy_grid"
    LANE = "lane"


class _SensorBase(_Frozen):
    """Common settings of the cheap student sensors."""

    range_m: float = Field(default=60.0, gt=0, le=500, description="detection range [m]")


class KinematicsSensorConfig(_SensorBase):
    """The K nearest vehicles within range, ego-relative, noisy, with dropout and latency."""

    type: Literal[SensorKind.KINEMATICS] = SensorKind.KINEMATICS
    vehicles: int = Field(default=5, ge=1, le=64, description="K, the vehicles reported")
    position_noise_m: float = Field(default=0.5, ge=0, description="Gaussian sigma on relative position [m]")
    velocity_noise_mps: float = Field(
        default=0.3, ge=0, description="Gaussian sigma on relative velocity [m/s]"
    )
    dropout: float = Field(default=0.05, ge=0, lt=1, description="probability a vehicle is missed each step")
    latency_steps: int = Field(default=0, ge=0, le=50, description="decision steps of delay")


class LidarSensorConfig(_SensorBase):
    """N beams around the ego; each returns the distance to the first vehicle hit."""

    type: Literal[SensorKind.LIDAR] = SensorKind.LIDAR
    beams: int = Field(default=32, ge=4, le=1024)
    range_noise_m: float = Field(default=0.3, ge=0, description="Gaussian sigma on each range [m]")


class OccupancyGridSensorConfig(_Frozen):
    """An ego-centred grid of cells marking occupancy and relative velocity."""

    type: Literal[SensorKind.OCCUPANCY_GRID] = SensorKind.OCCUPANCY_GRID
    cells: tuple[int, int] = Field(default=(12, 5), description="(longitudinal, lateral) cell counts")
    extent_m: tuple[float, float] = Field(
        default=(60.0, 15.0), description="(longitudinal, lateral) half-extent around the ego [m]"
    )

    @field_validator("cells")
    @classmethod
    def _cells_positive(cls, v: tuple[int, int]) -> tuple[int, int]:
        if min(v) < 1 or max(v) > 128:
            raise ValueError("cells must be between 1 and 128 in each direction")
        return v

    @field_validator("extent_m")
    @classmethod
    def _extent_positive(cls, v: tuple[float, float]) -> tuple[float, float]:
        if min(v) <= 0:
            raise ValueError("extent_m must be positive in each direction")
        return v


class LaneSensorConfig(_Frozen):
    """A lane camera: the ego's offset and heading error to its lane, and the lane's bend a little ahead."""

    type: Literal[SensorKind.LANE] = SensorKind.LANE
    offset_noise_m: float = Field(
        default=0.2, ge=0, le=5, description="Gaussian sigma on the lateral offset [m]"
    )
    heading_noise_rad: float = Field(
        default=0.02,
        ge=0,
        le=1,
        description="Gaussian sigma on the heading error and each preview angle [rad]",
    )
    preview_m: tuple[float, ...] = Field(
        default=(5.0,),
        description="distances ahead at which the lane's heading change is measured [m]; the expert sees "
        "the whole lane exactly",
    )
    latency_steps: int = Field(default=0, ge=0, le=50, description="decision steps of delay")

    @field_validator("preview_m")
    @classmethod
    def _preview(cls, v: tuple[float, ...]) -> tuple[float, ...]:
        if len(v) > 16 or any(not 0 < d <= 200 for d in v):
            raise ValueError("preview_m: at most 16 distances, each in (0, 200] m")
        return v


SensorConfig = Annotated[
    KinematicsSensorConfig | LidarSensorConfig | OccupancyGridSensorConfig | LaneSensorConfig,
    Field(discriminator="type"),
]
