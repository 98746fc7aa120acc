"""Shared test helpers: hand-built worlds (no simulator, every array filled, one straight lane)."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import pytest

from drive_il.sim.world import IDMParameters, Lane, VehicleStates, World

LANE = Lane(
    id=0,
    key="a->b:0",
    segment="a->b",
    index_in_segment=0,
    centerline_m=np.array([[0.0, 0.0], [1000.0, 0.0]]),
    width_m=4.0,
    speed_limit_mps=30.0,
    length_m=1000.0,
)


def _column(values: Sequence[float] | None, n: int, default: float) -> np.ndarray:
    if values is None:
        return np.full(n, default, dtype=np.float64)
    out = np.asarray(values, dtype=np.float64)
    assert out.shape == (n,), f"expected {n} values, got {out.shape}"
    return out


def build_world(
    positions: Sequence[Sequence[float]],
    headings: Sequence[float] | None = None,
    speeds: Sequence[float] | None = None,
    *,
    lengths: Sequence[float] | None = None,
    widths: Sequence[float] | None = None,
    lateral_offsets: Sequence[float] | None = None,
    lane_headings: Sequence[float] | None = None,
    step: int = 0,
) -> World:
    """A world with one vehicle per row of ``positions`` [m] (row 0 the ego), 5 m x 2 m by default."""
    position = np.asarray(positions, dtype=np.float64).reshape(-1, 2)
    n = position.shape[0]
    nan = np.full(n, np.nan)
    idm = IDMParameters(
        desired_speed_mps=nan.copy(),
        comfort_accel_mps2=nan.copy(),
        time_headway_s=nan.copy(),
        min_gap_m=nan.copy(),
        max_accel_mps2=nan.copy(),
        comfort_decel_mps2=nan.copy(),
        delta=nan.copy(),
        politeness=nan.copy(),
        lane_change_min_gain_mps2=nan.copy(),
        lane_change_max_braking_mps2=nan.copy(),
    )
    vehicles = VehicleStates(
        id=np.arange(n, dtype=np.int64),
        position_m=position,
        heading_rad=_column(headings, n, 0.0),
        speed_mps=_column(speeds, n, 0.0),
        length_m=_column(lengths, n, 5.0),
        width_m=_column(widths, n, 2.0),
        lane_id=np.zeros(n, dtype=np.int32),
        lane_longitudinal_m=position[:, 0].copy(),
        lateral_offset_m=_column(lateral_offsets, n, 0.0),
        lane_heading_rad=_column(lane_headings, n, 0.0),
        target_lane_id=np.full(n, -1, dtype=np.int32),
        target_speed_mps=nan.copy(),
        crashed=np.zeros(n, dtype=bool),
        on_road=np.ones(n, dtype=bool),
        idm=idm,
    )
    return World(time_s=float(step), step=step, vehicles=vehicles, lanes=(LANE,))


@pytest.fixture
def make_world() -> Callable[..., World]:
    """:func:`build_world`, for tests: ``make_world(positions, headings=None, speeds=None, ...)``."""
    return build_world
