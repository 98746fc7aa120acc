"""The lane-jump hazard on synthetic arrays: three lanes at y = 0, 4, 8 m, 4 m wide."""

import numpy as np

from drive_il.experts.lane_jumps import lane_jump_hazard, straddled_boundaries

CENTRES = np.array([0.0, 4.0, 8.0])
HALF_WIDTH = np.full((1, 1), 1.0)


def _hazard(ego_y: float, other_y: float, alongside: bool = True, centres=CENTRES) -> bool:
    return bool(
        lane_jump_hazard(
            np.array([[ego_y]]),
            HALF_WIDTH,
            np.array([[[other_y]]]),
            np.array([[[alongside]]]),
            lane_centres_m=centres,
            lane_width_m=4.0,
        )[0, 0]
    )


def test_a_box_across_a_boundary_straddles_it_one_inside_a_lane_does_not():
    boundaries = np.array([2.0, 6.0])
    got = straddled_boundaries(np.array([[1.5, 0.5, 6.9]]), np.full((1, 3), 1.0), boundaries)
    assert got[0].tolist() == [[True, False], [False, False], [False, True]]


def test_straddling_lanes_0_and_1_a_vehicle_alongside_in_lane_2_is_a_hazard():
    assert _hazard(ego_y=2.5, other_y=8.0)
    assert _hazard(ego_y=5.5, other_y=0.0), "the mirror case: lanes 1 and 2, a vehicle in lane 0"


def test_no_hazard_inside_a_lane_behind_or_ahead_or_off_the_lanes():
    assert not _hazard(ego_y=4.0, other_y=8.0), "in the middle of lane 1: SUMO sees the ego there"
    assert not _hazard(ego_y=2.5, other_y=8.0, alongside=False)
    assert not _hazard(ego_y=2.5, other_y=11.0), "beyond every lane (a ramp beside the road)"


def test_a_vehicle_in_the_straddled_pair_is_for_the_ordinary_collision_check():
    assert not _hazard(ego_y=2.5, other_y=4.0)
    assert not _hazard(ego_y=2.5, other_y=0.0)


def test_two_lanes_have_no_lane_beside_a_pair():
    assert not _hazard(ego_y=2.0, other_y=0.0, centres=CENTRES[:2])


def test_lane_centres_in_any_order():
    assert _hazard(ego_y=2.5, other_y=8.0, centres=CENTRES[::-1].copy())


def test_rows_and_steps_are_judged_apart():
    ego_y = np.array([[4.0, 2.5], [4.0, 4.0]])
    others = np.full((2, 2, 1), 8.0)
    got = lane_jump_hazard(
        ego_y, np.ones((2, 2)), others, np.ones((2, 2, 1), bool), lane_centres_m=CENTRES, lane_width_m=4.0
    )
    assert got.tolist() == [[False, True], [False, False]]
