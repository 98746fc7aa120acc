"""Oriented-box contact on synthetic boxes: rotated overlaps, near misses, and the broad phase."""

from __future__ import annotations

import numpy as np
import pytest

from drive_il.experts.boxes import boxes_overlap, contacts

SQUARE = np.array([1.0, 1.0])
DIAMOND = np.pi / 4


@pytest.mark.parametrize(
    ("centre", "heading", "touch"),
    [
        ((1.9, 0.0), 0.0, True),  # aligned, overlapping by 0.1 m
        ((2.1, 0.0), 0.0, False),  # aligned, 0.1 m apart
        ((2.3, 0.0), DIAMOND, True),  # a diamond's vertex 0.11 m inside the square
        ((2.5, 0.0), DIAMOND, False),  # 0.09 m outside: the circles meet, an edge normal separates
        ((1.6, 1.6), DIAMOND, True),  # the diamond's edge cuts the square's corner
        ((1.8, 1.8), DIAMOND, False),  # near miss across the corner: only the diamond's normal separates
    ],
)
def test_rotated_squares(centre, heading, touch):
    got = boxes_overlap(np.zeros(2), 0.0, SQUARE, np.array(centre), heading, SQUARE)
    assert bool(got) is touch
    swapped = boxes_overlap(np.array(centre), heading, SQUARE, np.zeros(2), 0.0, SQUARE)
    assert bool(swapped) is touch


def test_a_car_crossing_in_front_of_another_at_right_angles():
    car = np.array([2.5, 1.0])
    # the crossing car's side is 0.2 m from the first car's front bumper, then 0.2 m into it
    assert not boxes_overlap(np.zeros(2), 0.0, car, np.array([3.7, 0.0]), np.pi / 2, car)
    assert boxes_overlap(np.zeros(2), 0.0, car, np.array([3.3, 0.0]), np.pi / 2, car)


def test_contacts_equals_the_exact_test_everywhere():
    rng = np.random.default_rng(0)
    n = 5000
    a, b = rng.uniform(-6, 6, (n, 2)), rng.uniform(-6, 6, (n, 2))
    ha, hb = rng.uniform(-np.pi, np.pi, n), rng.uniform(-np.pi, np.pi, n)
    half_a, half_b = rng.uniform(0.5, 3.0, (n, 2)), rng.uniform(0.5, 3.0, (n, 2))
    exact = boxes_overlap(a, ha, half_a, b, hb, half_b)
    assert 0.05 < exact.mean() < 0.6  # both outcomes are well represented
    np.testing.assert_array_equal(contacts(a, ha, half_a, b, hb, half_b), exact)


def test_the_exact_test_agrees_with_point_sampling():
    rng = np.random.default_rng(1)
    half = np.array([2.5, 1.0])
    grid = np.stack(np.meshgrid(np.linspace(-1, 1, 41), np.linspace(-1, 1, 41)), -1).reshape(-1, 2) * half
    disagreements = 0
    for _ in range(300):
        centre, heading = rng.uniform(-6, 6, 2), rng.uniform(-np.pi, np.pi)
        c, s = np.cos(heading), np.sin(heading)
        points = centre + grid @ np.array([[c, s], [-s, c]])  # the second box, densely sampled
        inside = (np.abs(points) <= half).all(axis=1).any()
        got = bool(boxes_overlap(np.zeros(2), 0.0, half, centre, heading, half))
        # sampling can miss a sliver of overlap, never invent one
        assert got or not inside
        disagreements += got != inside
    assert disagreements <= 6
