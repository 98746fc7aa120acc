"""An ego-centred occupancy grid: which cells around the ego hold a vehicle, and how fast it closes in.

A fixed spatial layout (rather than a list sorted by distance) lets a
convolutional policy reason about where traffic is, independent of how many
vehicles there are.
"""

from __future__ import annotations

import numpy as np

from drive_il.config import OccupancyGridSensorConfig, SensorKind
from drive_il.sensors.base import Sensor, config_params, others_in_ego_frame
from drive_il.sensors.spec import FeatureSpec
from drive_il.sim.world import World

CHANNELS = ("presence", "dvx_mps", "dvy_mps")
CHANNEL_UNITS = ("1", "m/s", "m/s")


def cell_indices(
    dpos_m: np.ndarray, cells: tuple[int, int], extent_m: tuple[float, float]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Grid cell of each ego-frame position.

    Args:
        dpos_m: ``(N, 2)`` positions in the ego frame [m].
        cells: ``(nx, ny)`` cell counts along x (forward) and y.
        extent_m: ``(ex, ey)``; the grid covers ``[-ex, ex] x [-ey, ey]`` [m].

    Returns:
        ``(ix, iy, inside)``, each ``(N,)``: integer cell indices (``ix = 0`` at ``x = -ex``,
        ``iy = 0`` at ``y = -ey``; a position on the far edge belongs to the last cell), and
        whether the position lies on the grid at all (indices are meaningless where not).
    """
    nx, ny = cells
    ex, ey = extent_m
    inside = (np.abs(dpos_m[:, 0]) <= ex) & (np.abs(dpos_m[:, 1]) <= ey)
    ix = np.clip(np.floor((dpos_m[:, 0] + ex) * (nx / (2.0 * ex))), 0, nx - 1).astype(np.int64)
    iy = np.clip(np.floor((dpos_m[:, 1] + ey) * (ny / (2.0 * ey))), 0, ny - 1).astype(np.int64)
    return ix, iy, inside


def nearest_per_cell(flat_cell: np.ndarray, distance_m: np.ndarray) -> np.ndarray:
    """Indices of the entry nearest to the ego in each distinct cell (ties: the earlier entry)."""
    order = np.lexsort((distance_m, flat_cell))
    _, first = np.unique(flat_cell[order], return_index=True)
    return order[first]


class OccupancyGridSensor(Sensor):
    """Occupancy and relative velocity on an ego-centred, ego-aligned grid; float32 ``(3, nx, ny)``.

    The grid spans ``[-ex, ex]`` along the ego heading (axis 1, index 0 the rearmost cells)
    and ``[-ey, ey]`` across it (axis 2, index 0 at ``y = -ey``; on highway-env's road +y is
    the ego's right), in the ego frame of :mod:`drive_il.sensors.base`. Channels:

    * 0 ``presence``: 1 where some other vehicle's centre falls in the cell, else 0;
    * 1 ``dvx_mps``, 2 ``dvy_mps``: that vehicle's velocity minus the ego's, in the ego frame,
      0 in empty cells.

    When several centres share a cell, the vehicle nearest to the ego fills it. Vehicles
    off the grid and the ego itself are ignored. The sensor is exact and draws no randomness.
    """

    def __init__(self, config: OccupancyGridSensorConfig | None = None) -> None:
        super().__init__()
        self.config = config if config is not None else OccupancyGridSensorConfig()
        nx, ny = self.config.cells
        names, units = [], []
        for channel, unit in zip(CHANNELS, CHANNEL_UNITS, strict=True):
            for ix in range(nx):
                names += [f"{channel}.x{ix:02d}.y{iy:02d}" for iy in range(ny)]
                units += [unit] * ny
        self._spec = FeatureSpec(
            names=tuple(names),
            units=tuple(units),
            shape=(len(CHANNELS), nx, ny),
            sensor=SensorKind.OCCUPANCY_GRID.value,
            params=tuple(config_params(self.config).items()),
        )

    @property
    def spec(self) -> FeatureSpec:
        return self._spec

    def observe(self, world: World) -> np.ndarray:
        self._require_rng()
        dpos, dvel = others_in_ego_frame(world)
        ix, iy, inside = cell_indices(dpos, self.config.cells, self.config.extent_m)
        grid = np.zeros(self._spec.shape, dtype=np.float32)
        on_grid = np.flatnonzero(inside)
        if on_grid.size:
            ny = self.config.cells[1]
            flat = ix[on_grid] * ny + iy[on_grid]
            pick = on_grid[nearest_per_cell(flat, np.hypot(dpos[on_grid, 0], dpos[on_grid, 1]))]
            grid[0, ix[pick], iy[pick]] = 1.0
            grid[1, ix[pick], iy[pick]] = dvel[pick, 0]
            grid[2, ix[pick], iy[pick]] = dvel[pick, 1]
        return grid
