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
