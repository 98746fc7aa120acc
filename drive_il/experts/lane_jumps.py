"""Vehicles that may jump into a lane the ego straddles: other drivers who change lanes in one step.

SUMO without its sublane model keeps every vehicle on exactly one lane: a lane change
is a jump from one centre line to the next within a single 0.1 s step, and a driver
checks the gaps on the lane it jumps to against the vehicles *registered* there. The
ego driven by a policy moves sideways continuously (:mod:`drive_il.sim.sumo_ego`), but
SUMO registers it on one lane at a time. While its box straddles two lanes, SUMO's
drivers beside the pair see one of the two lanes free and may jump into it, onto the
ego's true box. Nothing in the world says who will (LC2013's wishes are not exposed),
so the planner, told that the simulator works this way (``expert.instant_lane_changes``),
treats any vehicle alongside in a lane next to a straddled pair as a contact.
Measured on sumo-onramp, validation seeds 200000-200359: all four expert collisions
were a lane change beside such a vehicle or a junction jump (see the scenario file).
"""

from __future__ import annotations

import numpy as np


def straddled_boundaries(
    ego_y_m: np.ndarray, ego_half_width_m: np.ndarray, boundaries_m: np.ndarray
) -> np.ndarray:
    """``(R, T+1, K-1)`` whether the ego's box crosses each lane boundary.

    ``ego_y_m`` and ``ego_half_width_m`` are ``(R, T+1)`` lateral centre and half the lateral
    extent of the ego's box [m]; ``boundaries_m`` ``(K-1,)`` the lateral positions between
    adjacent lanes, sorted [m].
    """
    return np.abs(ego_y_m[:, :, None] - boundaries_m[None, None, :]) < ego_half_width_m[:, :, None]


def lane_jump_hazard(
    ego_y_m: np.ndarray,
    ego_half_width_m: np.ndarray,
    others_y_m: np.ndarray,
    alongside: np.ndarray,
    *,
    lane_centres_m: np.ndarray,
    lane_width_m: float,
) -> np.ndarray:
    """``(R, T+1)`` whether a vehicle alongside could jump into a lane the ego straddles.

    Args:
        ego_y_m, ego_half_width_m: ``(R, T+1)`` the ego's lateral centre and half extent [m].
        others_y_m: ``(R, T+1, N)`` the other vehicles' predicted lateral positions [m].
        alongside: ``(R, T+1, N)`` whether each overlaps the ego longitudinally (margins included).
        lane_centres_m: ``(K,)`` lane centres of the ego's segment [m], any order.
        lane_width_m: lane width [m]; a vehicle farther than half of it from every centre is on
            no lane of the segment and is ignored.

    A straddle of the boundary between sorted lanes ``b`` and ``b+1`` is threatened by vehicles
    in lanes ``b-1`` and ``b+2``: each sees one lane of the pair free of the ego's stand-in.
    """
    centres = np.sort(np.asarray(lane_centres_m, dtype=float))
    if centres.shape[0] < 3:
        return np.zeros(ego_y_m.shape, dtype=bool)
    boundaries = 0.5 * (centres[1:] + centres[:-1])
    straddle = straddled_boundaries(ego_y_m, ego_half_width_m, boundaries)  # (R, T+1, K-1)
    lane = np.abs(others_y_m[..., None] - centres).argmin(axis=-1)  # (R, T+1, N)
    on_lane = np.abs(others_y_m - centres[lane]) < 0.5 * lane_width_m
    hazard = np.zeros(others_y_m.shape, dtype=bool)
    for offset in (1, -2):  # the boundary just beyond the vehicle's lane, on either side of the pair
        b = lane + offset
        valid = (b >= 0) & (b < boundaries.shape[0])
        crossed = np.take_along_axis(straddle, np.clip(b, 0, boundaries.shape[0] - 1), axis=2)
        hazard |= valid & crossed
    return (hazard & on_lane & alongside).any(axis=2)
