"""Time-to-collision on hand-built worlds."""

from __future__ import annotations

import numpy as np
import pytest

from drive_il.sim.safety import TTC_CAP_S, gap_ahead_m, time_to_collision_s


def test_closing_leader(make_world):
    # ego at 0 doing 30 m/s, leader 25 m ahead (20 m bumper gap) doing 20 m/s: 2 s
    world = make_world([[0, 0], [25, 0]], speeds=[30, 20])
    assert time_to_collision_s(world) == pytest.approx(2.0)


def test_receding_or_absent_leader_is_capped(make_world):
    assert time_to_collision_s(make_world([[0, 0], [25, 0]], speeds=[20, 30])) == TTC_CAP_S
    assert time_to_collision_s(make_world([[0, 0]], speeds=[20])) == TTC_CAP_S


def test_vehicle_in_the_next_lane_or_behind_is_ignored(make_world):
    assert time_to_collision_s(make_world([[0, 0], [25, 4]], speeds=[30, 0])) == TTC_CAP_S
    assert time_to_collision_s(make_world([[0, 0], [-25, 0]], speeds=[0, 30])) == TTC_CAP_S


def test_overlap_is_zero(make_world):
    assert time_to_collision_s(make_world([[0, 0], [3, 0.5]], speeds=[10, 10])) == 0.0


def test_frame_follows_the_ego_heading(make_world):
    # the same situation rotated by 90 degrees
    world = make_world([[0, 0], [0, 25]], headings=[np.pi / 2, np.pi / 2], speeds=[30, 20])
    assert time_to_collision_s(world) == pytest.approx(2.0)


def test_gap_ahead_is_the_bumper_gap_in_the_ego_lane(make_world):
    # 25 m between centres of two 5 m cars: 20 m; a car in the next lane or behind is no leader
    assert gap_ahead_m(
        make_world([[0, 0], [25, 0], [10, 4], [-8, 0]], speeds=[30, 20, 0, 0])
    ) == pytest.approx(20)
    assert gap_ahead_m(make_world([[0, 0], [10, 4]], speeds=[30, 0])) == np.inf
    assert gap_ahead_m(make_world([[0, 0], [3, 0.5]], speeds=[10, 10])) == 0.0
