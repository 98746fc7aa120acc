from __future__ import annotations

import math

import numpy as np
import pytest

from drive_il.config import OccupancyGridSensorConfig
from drive_il.sensors.occupancy import OccupancyGridSensor, cell_indices

# 12 x 5 cells over [-60, 60] x [-15, 15]: each cell is 10 m long and 6 m wide.
CONFIG = OccupancyGridSensorConfig(cells=(12, 5), extent_m=(60.0, 15.0))


def sensor(config: OccupancyGridSensorConfig = CONFIG) -> OccupancyGridSensor:
    s = OccupancyGridSensor(config)
    s.reset(np.random.default_rng(0))
    return s


def at_relative(make_world, ego_xy, ego_heading, offsets, *, ego_speed=0.0, speeds=None, headings=None):
    """A world whose other vehicles sit at ``offsets`` in the ego frame."""
    c, s = math.cos(ego_heading), math.sin(ego_heading)
    offsets = np.asarray(offsets, dtype=float).reshape(-1, 2)
    world_xy = np.asarray(ego_xy) + offsets @ np.array([[c, s], [-s, c]])
    n = len(offsets)
    return make_world(
        np.vstack([ego_xy, world_xy]),
        headings=[ego_heading, *(headings if headings is not None else [ego_heading] * n)],
        speeds=[ego_speed, *(speeds if speeds is not None else [0.0] * n)],
    )


def test_output_is_float32_with_the_spec_shape(make_world):
    s = sensor()
    out = s.observe(make_world([[0, 0]]))
    assert out.dtype == np.float32
    assert out.shape == s.spec.shape == (3, 12, 5)
    assert len(s.spec.names) == math.prod(s.spec.shape)
    assert s.spec.names[0] == "presence.x00.y00"
    assert s.spec.names[5] == "presence.x01.y00"
    assert s.spec.names[60] == "dvx_mps.x00.y00"
    assert s.spec.units[0] == "1" and s.spec.units[60] == "m/s"


@pytest.mark.parametrize("ego_heading", [0.0, math.pi / 2, -2.0])
def test_vehicle_marks_the_cell_at_its_relative_position(make_world, ego_heading):
    world = at_relative(make_world, [100.0, 50.0], ego_heading, [[25.0, -7.0]], ego_speed=20.0, speeds=[25.0])
    out = sensor().observe(world)
    expected = np.zeros((12, 5))
    expected[8, 1] = 1.0  # x: floor((25 + 60) / 10) = 8; y: floor((-7 + 15) / 6) = 1
    np.testing.assert_array_equal(out[0], expected)
    assert out[1, 8, 1] == pytest.approx(5.0, abs=1e-4)
    assert out[2, 8, 1] == pytest.approx(0.0, abs=1e-4)
    assert not (out[1:] * (1.0 - out[0])).any(), "empty cells carry no velocity"


def test_relative_velocity_channels_are_in_the_ego_frame(make_world):
    world = at_relative(
        make_world, [0, 0], 0.0, [[-12.0, 4.0]], ego_speed=10.0, speeds=[10.0], headings=[0.3]
    )
    out = sensor().observe(world)
    ix, iy = 4, 3
    assert out[0, ix, iy] == 1.0
    assert out[1, ix, iy] == pytest.approx(10 * math.cos(0.3) - 10, abs=1e-4)
    assert out[2, ix, iy] == pytest.approx(10 * math.sin(0.3), abs=1e-4)


def test_vehicles_outside_the_extent_and_the_ego_are_ignored(make_world):
    world = at_relative(make_world, [0, 0], 0.4, [[60.5, 0.0], [0.0, -15.5], [-70.0, 20.0]])
    assert not sensor().observe(world).any()
    assert not sensor().observe(make_world([[0, 0]], speeds=[30.0])).any()


def test_the_far_edge_belongs_to_the_last_cell():
    ix, iy, inside = cell_indices(np.array([[60.0, 15.0], [-60.0, -15.0]]), (12, 5), (60.0, 15.0))
    assert inside.tolist() == [True, True]
    assert ix.tolist() == [11, 0] and iy.tolist() == [4, 0]


def test_nearest_vehicle_wins_a_shared_cell(make_world):
    world = at_relative(
        make_world, [0, 0], 0.0, [[28.0, 1.0], [21.0, -2.0], [25.0, 0.0]], speeds=[3.0, 7.0, 5.0]
    )
    out = sensor().observe(world)
    assert np.count_nonzero(out[0]) == 1
    assert out[0, 8, 2] == 1.0
    assert out[1, 8, 2] == pytest.approx(7.0)


def test_distinct_cells_are_all_marked(make_world):
    offsets = [[-55.0, -14.0], [55.0, 14.0], [0.5, 9.0], [-5.0, 0.0]]
    out = sensor().observe(at_relative(make_world, [3, -2], 1.0, offsets))
    marked = {tuple(map(int, c)) for c in np.argwhere(out[0])}
    assert marked == {(0, 0), (11, 4), (6, 4), (5, 2)}


def test_grid_is_deterministic_and_needs_a_reset(make_world):
    world = at_relative(make_world, [0, 0], 0.0, [[10.0, 3.0]], speeds=[5.0])
    a = OccupancyGridSensor(CONFIG)
    with pytest.raises(RuntimeError, match="reset"):
        a.observe(world)
    a.reset(np.random.default_rng(1))
    b = sensor()
    np.testing.assert_array_equal(a.observe(world), b.observe(world))
