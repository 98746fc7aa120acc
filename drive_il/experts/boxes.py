"""Contact between oriented boxes: the separating-axis test, vectorised over any leading shape.

Vehicles on curved paths are not aligned with one frame, so the planner's collision check
compares rectangles at their own headings. Two rectangles are disjoint exactly when some axis
among the four edge normals separates their projections; for rectangles with half extents
``(l, w)`` and a heading difference ``dh`` the projections' radii are closed forms in
``|cos dh|`` and ``|sin dh|``, so the test is a handful of array operations.
A cheap broad phase (circumscribed circles) first leaves the exact test to the few pairs that
may touch.
"""

from __future__ import annotations

import numpy as np


def boxes_overlap(
    centre_a_m: np.ndarray,
    heading_a_rad: np.ndarray,
    half_a_m: np.ndarray,
    centre_b_m: np.ndarray,
    heading_b_rad: np.ndarray,
    half_b_m: np.ndarray,
) -> np.ndarray:
    """Whether box a and box b overlap (touching counts), broadcasting over leading axes.

    Args:
        centre_*_m: ``(..., 2)`` centres, world frame [m].
        heading_*_rad: ``(...)`` headings of the boxes' long axes [rad].
        half_*_m: ``(..., 2)`` half length and half width [m].

    Returns:
        ``(...)`` bool.
    """
    delta = np.asarray(centre_b_m, float) - np.asarray(centre_a_m, float)
    ha, hb = np.asarray(heading_a_rad, float), np.asarray(heading_b_rad, float)
    la, wa = half_a_m[..., 0], half_a_m[..., 1]
    lb, wb = half_b_m[..., 0], half_b_m[..., 1]
    c, s = np.abs(np.cos(hb - ha)), np.abs(np.sin(hb - ha))
    ca, sa, cb, sb = np.cos(ha), np.sin(ha), np.cos(hb), np.sin(hb)
    dx, dy = delta[..., 0], delta[..., 1]
    return (
        (np.abs(dx * ca + dy * sa) <= la + lb * c + wb * s)
        & (np.abs(dy * ca - dx * sa) <= wa + lb * s + wb * c)
        & (np.abs(dx * cb + dy * sb) <= lb + la * c + wa * s)
        & (np.abs(dy * cb - dx * sb) <= wb + la * s + wa * c)
    )


def contacts(
    centre_a_m: np.ndarray,
    heading_a_rad: np.ndarray,
    half_a_m: np.ndarray,
    centre_b_m: np.ndarray,
    heading_b_rad: np.ndarray,
    half_b_m: np.ndarray,
) -> np.ndarray:
    """:func:`boxes_overlap` with a broad phase: the exact test only where the circles meet.

    Takes the same arguments, already broadcast to one shape ``(..., 2)`` / ``(...)``; returns
    ``(...)`` bool, equal to :func:`boxes_overlap` everywhere.
    """
    shape = np.broadcast_shapes(
        np.shape(centre_a_m), np.shape(centre_b_m), np.shape(half_a_m), np.shape(half_b_m)
    )
    ca, cb = np.broadcast_to(centre_a_m, shape), np.broadcast_to(centre_b_m, shape)
    ha, hb = np.broadcast_to(half_a_m, shape), np.broadcast_to(half_b_m, shape)
    reach = np.hypot(ha[..., 0], ha[..., 1]) + np.hypot(hb[..., 0], hb[..., 1])
    near = ((cb - ca) ** 2).sum(axis=-1) <= reach**2
    out = np.zeros(shape[:-1], bool)
    if not near.any():
        return out
    heading_a = np.broadcast_to(heading_a_rad, shape[:-1])[near]
    heading_b = np.broadcast_to(heading_b_rad, shape[:-1])[near]
    out[near] = boxes_overlap(ca[near], heading_a, ha[near], cb[near], heading_b, hb[near])
    return out
