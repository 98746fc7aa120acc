"""Lane-slot features on hand-built kinematics observations."""

from __future__ import annotations

import numpy as np
import pytest

from drive_il.learning.features import NO_GAP_M, lane_slots, lane_slots_one


def observation(rows: list[tuple[float, float, float]], k: int = 5) -> np.ndarray:
    """Ego row (1 lane left, 22 m/s, 1 lane right), then (dx, dy, dvx) vehicles, zero-padded to K."""
    obs = np.zeros((1 + k, 5), np.float32)
    obs[0] = [1, 22.0, 0.1, 0.0, 1]
    for i, (dx, dy, dvx) in enumerate(rows, start=1):
        obs[i] = [1, dx, dy, dvx, 0.0]
    return obs


def test_slots_pick_the_nearest_ahead_and_behind_in_each_band():
    obs = observation([(40, 0.3, -5.0), (20, 0.0, -2.0), (-10, 0.2, 3.0), (15, -4.1, 0.0), (-30, 3.9, 1.0)])
    f = lane_slots(obs[None])[0]
    ego, left, own, right = f[:5], f[5:11], f[11:17], f[17:23]
    assert ego.tolist() == pytest.approx([1, 22.0, 0.1, 0.0, 1])
    assert own.tolist() == pytest.approx([20, 2.0, 0.1, 10, 3.0, 0.3]), (
        "ahead: 20 m, closing 2 m/s; behind: 10 m gaining 3"
    )
    assert left[:3].tolist() == pytest.approx([15, 0.0, 0.0]) and left[3] == NO_GAP_M
    assert right[0] == NO_GAP_M and right[3:5].tolist() == pytest.approx([30, 1.0])


def test_absent_rows_are_ignored_and_the_scalar_path_agrees():
    rng = np.random.default_rng(0)
    batch = np.stack(
        [observation([tuple(rng.uniform([-50, -6, -5], [50, 6, 5])) for _ in range(3)]) for _ in range(50)]
    )
    batch[::3, 2, 0] = 0.0  # missed detections
    np.testing.assert_allclose(lane_slots(batch), np.array([lane_slots_one(o) for o in batch]), rtol=1e-6)
