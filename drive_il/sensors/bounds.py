"""The range each element of a sensor's array can take, from its :class:`FeatureSpec` alone.

What gymnasium's ``Box`` observation space needs (:mod:`drive_il.envs`): a finite bound wherever the
sensor guarantees one, and an infinite one wherever it does not. Gaussian measurement noise is
unbounded, so a noisy reading has no finite bound even where the true quantity has one (a vehicle's
``dx_m`` within ``range_m``); only a noise-free reading keeps the true quantity's bound.

The bounds are derived from the spec (sensor kind, element names, settings) rather than stored in it,
so that adding them changed no spec's fingerprint and every saved student and log still loads.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drive_il.sensors.spec import FeatureSpec

INF = math.inf


@dataclass(frozen=True, eq=False)
class FeatureBounds:
    """``low`` and ``high``, float32 arrays of the spec's shape; ``-inf`` / ``inf`` where a sensor has no bound."""

    low: np.ndarray
    high: np.ndarray


def _param(spec: FeatureSpec, key: str, default: float) -> float:
    try:
        return float(spec.param(key))
    except KeyError:
        return default


def _angle(noise: float) -> tuple[float, float]:
    """A wrapped angle [rad]: within ``[-pi, pi]`` unless noise is added after the wrap."""
    return (-math.pi, math.pi) if noise == 0.0 else (-INF, INF)


def _kinematics(name: str, spec: FeatureSpec) -> tuple[float, float]:
    column = name.split(".", 1)[1]
    if column in ("lanes_left", "lanes_right"):
        return 0.0, INF  # a count of lanes
    if column == "heading_error_rad":
        return _angle(0.0)  # the object-list sensor adds no heading noise
    if column == "presence":
        return 0.0, 1.0
    if column in ("dx_m", "dy_m") and _param(spec, "position_noise_m", 1.0) == 0.0:
        reach = _param(spec, "range_m", INF)  # centres within range_m of the ego's
        return -reach, reach
    return -INF, INF  # speeds (highway-env vehicles may reverse), noisy offsets and velocities


def _lane(name: str, spec: FeatureSpec) -> tuple[float, float]:
    if name == "heading_error_rad" or name.startswith("lane_heading_change_"):
        return _angle(_param(spec, "heading_noise_rad", 1.0))
    return -INF, INF  # the noisy offset; the speed, which may be negative


def _element_bounds(name: str, spec: FeatureSpec) -> tuple[float, float]:
    """``(low, high)`` of the element ``name`` of ``spec``'s array."""
    if spec.sensor == "kinematics":
        return _kinematics(name, spec)
    if spec.sensor == "lidar":
        return 0.0, _param(spec, "range_m", INF)  # readings are clipped to [0, range_m]
    if spec.sensor == "occupancy_grid":
        return (0.0, 1.0) if name.startswith("presence.") else (-INF, INF)
    if spec.sensor == "lane":
        return _lane(name, spec)
    return -INF, INF  # a sensor this module does not know: no claim


def feature_bounds(spec: FeatureSpec) -> FeatureBounds:
    """Per-element bounds of ``spec``'s array, shaped ``spec.shape``.

    The float32 bounds contain every float32 reading: a reading is the float32 rounding of a float64
    value within the float64 bound, and rounding to float32 is monotonic.
    """
    pairs = np.array([_element_bounds(name, spec) for name in spec.names], np.float64).reshape(-1, 2)
    low = pairs[:, 0].astype(np.float32).reshape(spec.shape)
    high = pairs[:, 1].astype(np.float32).reshape(spec.shape)
    return FeatureBounds(low=low, high=high)
