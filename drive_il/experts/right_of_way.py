"""Who yields where paths cross: highway-env's ``RegulatedRoad`` rule, vectorised over roll-out rows.

highway-env (``highway_env/road/regulation.py``) resolves conflicts twice a second: two vehicles
conflict when their constant-speed predictions along their routes, 0.25 s to 2.75 s ahead, bring
boxes of 1.5 times their length and 0.9 times their width into contact
(``is_conflict_possible``, with a centre-distance pre-check of one vehicle length); the one on the
lower-priority lane then yields, or, on equal priorities, the one the other is ahead of
(``respect_priorities``). A yielding vehicle's target speed is 0 until the next regulation finds
no conflict, when it becomes its lane's speed limit. A policy-driven ego (an ``MDPVehicle``) never
yields: the planner has to, by predicting that vehicles with priority do not stop for it.
"""

from __future__ import annotations

import math

import numpy as np

from drive_il.experts.boxes import boxes_overlap

REGULATION_S = 0.5
"""Interval between regulations (``REGULATION_FREQUENCY = 2`` Hz) [s]."""
CONFLICT_TIMES_S = np.arange(0.25, 3.0, 0.25)
"""``is_conflict_possible``'s prediction times (horizon 3 s, step 0.25 s) [s]."""
CONFLICT_BOX = (1.5, 0.9)
"""Scale of the conflict boxes: (length, width)."""


def conflicts(
    position_m: np.ndarray, heading_rad: np.ndarray, length_m: np.ndarray, width_m: np.ndarray
) -> np.ndarray:
    """Which pairs' predicted paths conflict, ``(R, P)`` bool over the pairs of :func:`pairs`.

    Args:
        position_m: ``(R, K, N, 2)`` every vehicle's constant-speed positions at K times [m].
        heading_rad: ``(R, K, N)`` their headings [rad].
        length_m, width_m: ``(N,)`` vehicle sizes [m].
    """
    first, second = pairs(length_m.shape[0])
    a, b = position_m[:, :, first], position_m[:, :, second]
    near = ((b - a) ** 2).sum(axis=-1) <= length_m[first] ** 2
    hit = np.zeros(near.shape, bool)
    if near.any():
        scale = np.array(CONFLICT_BOX)
        half = 0.5 * np.stack([length_m, width_m], axis=-1) * scale
        ha, hb = np.broadcast_to(half[first], a.shape)[near], np.broadcast_to(half[second], b.shape)[near]
        heading_a, heading_b = heading_rad[:, :, first][near], heading_rad[:, :, second][near]
        hit[near] = boxes_overlap(a[near], heading_a, ha, b[near], heading_b, hb)
    return hit.any(axis=1)


def pairs(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Every unordered pair of ``n`` vehicles, ``(P,)`` first and second indices, in highway-env's loop order."""
    return np.triu_indices(n, 1)


def yielding(
    conflict: np.ndarray,
    priority: np.ndarray,
    position_m: np.ndarray,
    heading_rad: np.ndarray,
    can_yield: np.ndarray,
) -> np.ndarray:
    """``(R, N)`` bool: the vehicles that yield in some conflict.

    Args:
        conflict: ``(R, P)`` from :func:`conflicts`.
        priority: ``(R, N)`` the priority of the lane each vehicle is on.
        position_m, heading_rad: ``(R, N, 2)``, ``(R, N)`` where they are now.
        can_yield: ``(N,)`` which vehicles obey the rule (not a policy-driven ego).
    """
    n = priority.shape[1]
    first, second = pairs(n)
    p1, p2 = priority[:, first], priority[:, second]
    ahead_of_1 = _front_distance(position_m[:, first], heading_rad[:, first], position_m[:, second])
    ahead_of_2 = _front_distance(position_m[:, second], heading_rad[:, second], position_m[:, first])
    first_yields = (p1 < p2) | ((p1 == p2) & (ahead_of_1 > ahead_of_2))
    incidence = np.eye(n)
    count = (conflict & first_yields).astype(float) @ incidence[first]
    count += (conflict & ~first_yields).astype(float) @ incidence[second]
    return (count > 0) & can_yield


def _front_distance(position_m: np.ndarray, heading_rad: np.ndarray, other_m: np.ndarray) -> np.ndarray:
    """highway-env's ``front_distance_to``: how far ``other`` is ahead along the heading [m]."""
    delta = other_m - position_m
    return delta[..., 0] * np.cos(heading_rad) + delta[..., 1] * np.sin(heading_rad)


def regulated_speeds(
    desired_mps: np.ndarray, was_yielding: np.ndarray, now_yielding: np.ndarray, speed_limit_mps: np.ndarray
) -> np.ndarray:
    """Target speeds after a regulation: 0 for yielders, the lane limit for those released, else unchanged."""
    released = np.where(np.isfinite(speed_limit_mps), speed_limit_mps, desired_mps)
    out = np.where(was_yielding, released, desired_mps)
    return np.where(now_yielding, 0.0, out)


def regulation_every(step_s: float) -> int:
    """Prediction steps between regulations."""
    return max(1, math.floor(REGULATION_S / step_s + 1e-9))
