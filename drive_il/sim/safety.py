"""Geometric safety measures on a :class:`~drive_il.sim.world.World`, free of any simulator.

Lane-free on purpose: vehicles are compared in the ego's frame, so the same
function serves straight highways, ramps, roundabouts and SUMO networks.
"""

from __future__ import annotations

import numpy as np

from drive_il.sim.geometry import relative_to_ego
from drive_il.sim.world import EGO_INDEX, World

TTC_CAP_S = 10.0
"""Times-to-collision above this [s] (or no closing vehicle at all) count as this value."""


def time_to_collision_s(world: World, *, cap_s: float = TTC_CAP_S) -> float:
    """Time until the ego reaches the nearest vehicle ahead in its path at current speeds [s].

    A vehicle is in the path when the ego-frame lateral distance between centres is
    below half the sum of the widths; the gap is bumper to bumper. Overlapping
    vehicles give 0; no closing vehicle gives ``cap_s``.
    """
    v = world.vehicles
    rel_pos, rel_vel = relative_to_ego(world)
    others = np.arange(len(v)) != EGO_INDEX
    half_width = 0.5 * (v.width_m + v.width_m[EGO_INDEX])
    half_length = 0.5 * (v.length_m + v.length_m[EGO_INDEX])
    in_path = others & (np.abs(rel_pos[:, 1]) < half_width) & (rel_pos[:, 0] > 0)
    if not in_path.any():
        return cap_s
    gap = rel_pos[in_path, 0] - half_length[in_path]
    closing = -rel_vel[in_path, 0]
    if (gap <= 0).any():
        return 0.0
    with np.errstate(divide="ignore"):
        ttc = np.where(closing > 0, gap / np.where(closing > 0, closing, 1.0), np.inf)
    return float(min(ttc.min(), cap_s))


def gap_ahead_m(world: World) -> float:
    """Bumper gap to the nearest vehicle ahead in the ego's lane [m]; ``inf`` when there is none.

    In the ego's lane: the ego-frame lateral distance between centres is below half the ego
    lane's width (the planner's headway band, :mod:`drive_il.experts.costs`). Overlapping
    vehicles give 0. The task cost's headway term reads it (:mod:`drive_il.learning.cost`).
    """
    v = world.vehicles
    rel_pos, _ = relative_to_ego(world)
    band_m = 0.5 * ego_lane_width_m(world)
    others = np.arange(len(v)) != EGO_INDEX
    ahead = others & (np.abs(rel_pos[:, 1]) < band_m) & (rel_pos[:, 0] > 0)
    if not ahead.any():
        return float("inf")
    half_length = 0.5 * (v.length_m + v.length_m[EGO_INDEX])
    return float(max((rel_pos[ahead, 0] - half_length[ahead]).min(), 0.0))


def lane_offset_ratio(world: World) -> float:
    """The ego's offset from its lane's centre line over the lane's width (signed; 0 off every lane)."""
    lane = world.vehicles.lane_id[EGO_INDEX]
    if lane < 0:
        return 0.0
    return float(world.vehicles.lateral_offset_m[EGO_INDEX]) / world.lanes[lane].width_m


DEFAULT_LANE_WIDTH_M = 4.0
"""highway-env's lane width [m], for an ego that is on no lane."""


def ego_lane_width_m(world: World) -> float:
    """Width of the ego's lane [m] (:data:`DEFAULT_LANE_WIDTH_M` off every lane)."""
    lane = world.vehicles.lane_id[EGO_INDEX]
    return world.lanes[lane].width_m if lane >= 0 else DEFAULT_LANE_WIDTH_M
