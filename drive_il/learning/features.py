"""Fixed feature maps a student applies to its own sensor output before the network.

Measured on the default scenario (same 6,114 labels, 20 evaluation episodes): the raw
object list gave 90% collisions, raw plus lane slots 40%, lane slots alone 30%.

They use nothing but the sensor's array (the student still sees only its sensor); they
re-express it in a form a small network learns from few labels. The ``kinematics``
sensor lists the K nearest vehicles in order of distance, so "the car ahead in my lane"
sits in a different row every step; :func:`lane_slots` gathers, for the ego's lane and the
lanes beside it, the nearest vehicle ahead and behind, their gaps and closing speeds.
"""

from __future__ import annotations

import enum

import numpy as np

from drive_il.sensors.spec import FeatureSpec

LANE_WIDTH_M = 4.0
BANDS = (-1, 0, 1)
"""Lateral bands relative to the ego: the lane on the ego's -y side, its own, the +y side."""
NO_GAP_M = 100.0
"""Gap reported when no vehicle is seen in a slot [m]."""


class FeatureMap(enum.StrEnum):
    RAW = "raw"
    LANE_SLOTS = "lane_slots"


def lane_slots(observations: np.ndarray) -> np.ndarray:
    """``(B, 1+K, 5)`` kinematics observations to ``(B, 5 + 3 * 6)`` slot features, float32.

    Per band: gap to the nearest vehicle ahead [m] (bumper distance approximated by centre
    distance), its closing speed [m/s] (positive when the ego gains on it), the inverse
    time-to-collision [1/s], and the same three for the nearest vehicle behind (closing when
    it gains on the ego). Empty slots read ``NO_GAP_M`` and zero speeds.
    """
    obs = np.asarray(observations, np.float32)
    ego = obs[:, 0, :]
    others = obs[:, 1:, :]
    present = others[..., 0] > 0.5
    dx, dy, dvx = others[..., 1], others[..., 2], others[..., 3]
    band = np.rint(dy / LANE_WIDTH_M)
    out = [ego]
    for b in BANDS:
        in_band = present & (band == b)
        for ahead in (True, False):
            mask = in_band & ((dx > 0) if ahead else (dx <= 0))
            distance = np.where(mask, np.abs(dx), np.inf)
            k = distance.argmin(axis=1)
            found = np.isfinite(distance[np.arange(len(obs)), k])
            gap = np.where(found, distance[np.arange(len(obs)), k], NO_GAP_M)
            rel = dvx[np.arange(len(obs)), k]
            closing = np.where(found, -rel if ahead else rel, 0.0)
            out += [
                gap[:, None],
                closing[:, None],
                (np.maximum(closing, 0.0) / np.maximum(gap, 1.0))[:, None],
            ]
    return np.concatenate(out, axis=1).astype(np.float32)


def lane_slots_one(observation: np.ndarray) -> list[float]:
    """:func:`lane_slots` of a single ``(1+K, 5)`` observation in plain Python.

    At batch size 1 a loop over K rows costs a few microseconds where the vectorised version
    pays numpy's per-call overhead some forty times; the student decides one state at a time.
    """
    rows = observation.tolist()
    best = {(b, ahead): (NO_GAP_M, 0.0, False) for b in BANDS for ahead in (True, False)}
    for presence, dx, dy, dvx, _ in rows[1:]:
        if presence <= 0.5:
            continue
        b = round(dy / LANE_WIDTH_M)
        if b not in BANDS:
            continue
        ahead = dx > 0
        gap = abs(dx)
        current = best[(b, ahead)]
        if not current[2] or gap < current[0]:
            best[(b, ahead)] = (gap, -dvx if ahead else dvx, True)
    out = list(rows[0])
    for b in BANDS:
        for ahead in (True, False):
            gap, closing, _ = best[(b, ahead)]
            out += [gap, closing, max(closing, 0.0) / max(gap, 1.0)]
    return out


def featurize(observations: np.ndarray, feature_map: FeatureMap) -> np.ndarray:
    """``(B, *spec.shape)`` observations to the network's ``(B, F)`` input."""
    if feature_map is FeatureMap.RAW:
        return np.asarray(observations, np.float32).reshape(len(observations), -1)
    return lane_slots(observations)


def default_feature_map(spec: FeatureSpec) -> FeatureMap:
    """Lane slots for the object-list sensor, the raw array for the others."""
    return FeatureMap.LANE_SLOTS if spec.sensor == "kinematics" and len(spec.shape) == 2 else FeatureMap.RAW
