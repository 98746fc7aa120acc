"""Where an animation's camera looks: along the road with the ego, never sideways with it.

Two modes, chosen once per episode (:func:`camera_for`):

- **fixed lateral centre** when the whole road network's width fits the picture (highways, merges,
  on-ramps): the picture's vertical centre is the network's, its horizontal centre the ego's x, so
  lane changes move the ego on a road that stays put;
- **the road's centre** otherwise (exits, intersections, roundabouts, SUMO networks): the camera
  follows the centre of the road segment the ego drives on, the mean of its lanes' nearest centre-line
  points (:func:`road_centres`), averaged over a few decisions so that passing from one segment to the
  next glides; a lane change keeps the segment, so it does not move the camera either.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drive_il.recording.animation import Track
from drive_il.sim.world import EGO_INDEX, Lane, World

WIDTH_PX = 480
PX_PER_M = 4.0
BAND_PX = 28
"""Height of the overlay band above the road [px]: two lines of text."""
MARGIN_M = 4.0
MIN_VIEW_M, MAX_VIEW_M = 16.0, 60.0
"""Bounds of the picture's height in road metres: a 1-lane road is not a sliver, a roundabout not a poster."""
ROAD_VIEW_M = 40.0
"""The picture's height when the camera follows the road's centre [m]."""
SMOOTHING_DECISIONS = 2
"""Half-width of the moving average of the road's centre [decisions]."""


@dataclass(frozen=True)
class Camera:
    """Screen placement for a whole episode.

    Attributes:
        height_px: the road area's height [px].
        y_m: the world y at the picture's vertical centre [m]; None follows the road's centre.
    """

    height_px: int
    y_m: float | None = None


def camera_for(lanes: tuple[Lane, ...]) -> Camera:
    """The episode's camera mode (see the module docstring) and picture height."""
    ys = np.concatenate([lane.centerline_m[:, 1] for lane in lanes]) if lanes else np.zeros(1)
    half = max((lane.width_m for lane in lanes), default=4.0) / 2
    low, high = float(ys.min()) - half, float(ys.max()) + half
    span = high - low + 2 * MARGIN_M
    if span <= MAX_VIEW_M:
        return Camera(height_px=round(max(span, MIN_VIEW_M) * PX_PER_M), y_m=(low + high) / 2)
    return Camera(height_px=round(ROAD_VIEW_M * PX_PER_M))


def nearest_on(line_m: np.ndarray, point_m: np.ndarray) -> np.ndarray:
    """The point of the polyline ``(M, 2)`` nearest to ``point_m`` ``(2,)`` [m]."""
    a, b = line_m[:-1], line_m[1:]
    d = b - a
    t = np.clip(np.einsum("ij,ij->i", point_m - a, d) / np.maximum(np.einsum("ij,ij->i", d, d), 1e-12), 0, 1)
    candidates = a + t[:, None] * d
    return candidates[np.argmin(np.linalg.norm(candidates - point_m, axis=1))]


def road_centre(world: World) -> np.ndarray:
    """The centre of the ego's road segment where the ego is ``(2,)`` [m].

    The ego itself when it is on no lane, or farther from that centre than the segment is wide (past
    the end of its lane, say), so that it never leaves the picture.
    """
    ego = world.vehicles.position_m[EGO_INDEX]
    lane_id = int(world.vehicles.lane_id[EGO_INDEX])
    if lane_id < 0:
        return ego.copy()
    lanes = [lane for lane in world.lanes if lane.segment == world.lanes[lane_id].segment]
    centre = np.mean([nearest_on(lane.centerline_m, ego) for lane in lanes], axis=0)
    reach_m = sum(lane.width_m for lane in lanes) / 2 + max(lane.width_m for lane in lanes)
    return centre if np.linalg.norm(ego - centre) <= reach_m else ego.copy()


def smooth(path_m: np.ndarray, half: int = SMOOTHING_DECISIONS) -> np.ndarray:
    """A centred moving average ``(T, 2)``, the window shrunk symmetrically at the ends: a straight drive stays exact."""
    n = len(path_m)
    out = np.empty_like(path_m)
    for k in range(n):
        h = min(half, k, n - 1 - k)
        out[k] = path_m[k - h : k + h + 1].mean(axis=0)
    return out


def road_centres(track: Track) -> np.ndarray:
    """The camera's centre at each logged world ``(T, 2)`` [m] in the road-following mode."""
    return smooth(np.array([road_centre(w) for w in track.worlds]))


def frame_centres(track: Track, camera: Camera) -> list[np.ndarray | None]:
    """The centre per frame, in :func:`~.animation.poses` order; None frames follow the ego's x (fixed mode)."""
    n = len(track.worlds) - 1
    if camera.y_m is not None:
        return [None] * (sum(len(track.fractions(k)) for k in range(n)) + 1)
    path = road_centres(track)
    out = []
    for k in range(n):
        out += [path[k] + (path[k + 1] - path[k]) * a for a in track.fractions(k)]
    return [*out, path[n]]


def to_screen(points_m: np.ndarray, centre_m: np.ndarray, camera: Camera) -> np.ndarray:
    """``(M, 2)`` world points [m] to pixel coordinates (the road area starts below the band) [px].

    ``centre_m`` is the world point at the picture's centre; its y is ignored in the fixed mode.
    """
    y_centre = camera.y_m if camera.y_m is not None else centre_m[1]
    x = (points_m[:, 0] - centre_m[0]) * PX_PER_M + WIDTH_PX / 2
    y = (points_m[:, 1] - y_centre) * PX_PER_M + camera.height_px / 2 + BAND_PX
    return np.stack([x, y], axis=1)
