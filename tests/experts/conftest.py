"""Hand-built multi-lane worlds for the planner tests: a straight 3-lane road, vehicles by lane."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from drive_il.sim.world import IDMParameters, Lane, VehicleStates, World

LANE_WIDTH_M = 4.0


@dataclass(frozen=True)
class Car:
    """One vehicle: longitudinal position [m], lane index (0 = leftmost), speed [m/s].

    ``idm`` False gives a vehicle without IDM parameters, which the planner predicts at
    constant speed (a stopped car stays stopped). ``target_lane`` is its lane-change intention.
    """

    x: float
    lane: int
    speed: float
    idm: bool = True
    desired: float | None = None
    target_lane: int | None = None
    offset: float = 0.0


def lanes(count: int = 3) -> tuple[Lane, ...]:
    return tuple(
        Lane(
            id=k,
            key=f"a->b:{k}",
            segment="a->b",
            index_in_segment=k,
            centerline_m=np.array([[0.0, k * LANE_WIDTH_M], [10000.0, k * LANE_WIDTH_M]]),
            width_m=LANE_WIDTH_M,
            speed_limit_mps=30.0,
            length_m=10000.0,
        )
        for k in range(count)
    )


def idm_of(cars: list) -> IDMParameters:
    """The test drivers' IDM/MOBIL parameters: NaN for the ego (row 0) and cars with ``idm`` False.

    ``cars`` have ``idm``, ``speed`` and ``desired`` (None: drive at ``speed``).
    """

    def idm_column(value: float) -> np.ndarray:
        return np.array([value if (c.idm and i > 0) else np.nan for i, c in enumerate(cars)])

    return IDMParameters(
        desired_speed_mps=np.array(
            [
                (c.desired if c.desired is not None else c.speed) if (c.idm and i > 0) else np.nan
                for i, c in enumerate(cars)
            ]
        ),
        comfort_accel_mps2=idm_column(3.0),
        time_headway_s=idm_column(1.5),
        min_gap_m=idm_column(10.0),
        max_accel_mps2=idm_column(6.0),
        comfort_decel_mps2=idm_column(5.0),
        delta=idm_column(4.0),
        politeness=idm_column(0.0),
        lane_change_min_gain_mps2=idm_column(0.2),
        lane_change_max_braking_mps2=idm_column(2.0),
    )


def road_world(
    ego: Car, others: list[Car], *, lane_count: int = 3, ego_target_speed: float | None = None
) -> World:
    cars = [ego, *others]
    n = len(cars)
    nan = np.full(n, np.nan)

    idm = idm_of(cars)
    target_speed = np.array([c.speed for c in cars], float)
    target_speed[0] = ego.speed if ego_target_speed is None else ego_target_speed
    vehicles = VehicleStates(
        id=np.arange(n, dtype=np.int64),
        position_m=np.array([[c.x, c.lane * LANE_WIDTH_M + c.offset] for c in cars], float),
        heading_rad=np.zeros(n),
        speed_mps=np.array([c.speed for c in cars], float),
        length_m=np.full(n, 5.0),
        width_m=np.full(n, 2.0),
        lane_id=np.array([c.lane for c in cars], np.int32),
        lane_longitudinal_m=np.array([c.x for c in cars], float),
        lateral_offset_m=np.array([c.offset for c in cars], float),
        lane_heading_rad=np.zeros(n),
        target_lane_id=np.array([c.lane if c.target_lane is None else c.target_lane for c in cars], np.int32),
        target_speed_mps=np.where(np.arange(n) == 0, target_speed, nan),
        crashed=np.zeros(n, bool),
        on_road=np.ones(n, bool),
        idm=idm,
    )
    return World(time_s=0.0, step=0, vehicles=vehicles, lanes=lanes(lane_count))


@pytest.fixture
def world_with():
    return road_world
