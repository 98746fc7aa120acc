"""Drawing animation frames from :mod:`.animation` poses: a fixed camera and an overlay.

The camera follows the ego *along* the road (x) but never sideways: its lateral centre and the
picture's height come from the whole road network once per episode (:func:`camera_for`), so the
road stays put on screen while the ego changes lanes. Screen y is world y, as in highway-env's own
view (lane 0 at the top). The overlay band above the road says the time, the ego's speed, the
executed action and who drives; while the expert drives (a takeover) the road is shaded orange;
the terminal frame of a collision carries a red cross on the ego and ``CRASH``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from drive_il.learning.gates import TakeoverReason
from drive_il.recording.animation import Pose, Track, poses
from drive_il.sim.world import Lane

WIDTH_PX = 480
PX_PER_M = 4.0
BAND_PX = 16
"""Height of the overlay band above the road [px]."""
MARGIN_M = 4.0
MIN_VIEW_M, MAX_VIEW_M = 16.0, 60.0
"""Bounds of the picture's height in road metres: a 1-lane road is not a sliver, a roundabout not a poster."""
HOLD_S = 2.0
"""How long the last frame stays on screen [s]: the crash marker is seen."""
DASH_M, GAP_M = 3.0, 9.0
MIXING = TakeoverReason.MIXING.value
"""The control reason of a step DAgger's beta-mixing gave the expert: not a takeover, not shaded."""

ROAD, TAKEOVER, EDGE, DASH, BAND = (
    (96, 96, 100),
    (190, 120, 50),
    (235, 235, 235),
    (200, 200, 200),
    (250, 250, 250),
)
EGO, EGO_EXPERT, OTHER, CRASHED, TEXT, ALARM = (
    (40, 170, 80), (240, 140, 20), (70, 110, 200), (220, 30, 30), (20, 20, 20), (200, 0, 0)
)  # fmt: skip
GRASS = (60, 120, 60)
PALETTE = (ROAD, TAKEOVER, EDGE, DASH, BAND, EGO, EGO_EXPERT, OTHER, CRASHED, TEXT, ALARM, GRASS, (0, 0, 0),
           (255, 255, 255), *((g, g, g) for g in range(8, 256, 8)), *((255, g, g) for g in range(0, 256, 32)))  # fmt: skip
"""Every colour a frame uses, plus grey and red ramps for anti-aliased text: GIF frames share this palette."""


@dataclass(frozen=True)
class Camera:
    """Screen placement: the lateral centre ``y_m`` [m] and the road's height on screen ``height_px``."""

    y_m: float
    height_px: int


def camera_for(lanes: tuple[Lane, ...]) -> Camera:
    """One camera for the whole episode, centred laterally on the road network's y extent."""
    ys = np.concatenate([lane.centerline_m[:, 1] for lane in lanes]) if lanes else np.zeros(1)
    half_width = max((lane.width_m for lane in lanes), default=4.0) / 2
    low, high = float(ys.min()) - half_width, float(ys.max()) + half_width
    span = float(np.clip(high - low + 2 * MARGIN_M, MIN_VIEW_M, MAX_VIEW_M))
    return Camera(y_m=(low + high) / 2, height_px=round(span * PX_PER_M))


def to_screen(points_m: np.ndarray, camera_x_m: float, camera: Camera) -> np.ndarray:
    """``(M, 2)`` world points [m] to pixel coordinates of the road area (below the band) [px]."""
    x = (points_m[:, 0] - camera_x_m) * PX_PER_M + WIDTH_PX / 2
    y = (points_m[:, 1] - camera.y_m) * PX_PER_M + camera.height_px / 2 + BAND_PX
    return np.stack([x, y], axis=1)


def _resample(line_m: np.ndarray, spacing_m: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Points every ``spacing_m`` along a polyline and their arc length [m]; an unbounded lane is cut at 5 km."""
    seg = np.linalg.norm(np.diff(line_m, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    grid = np.arange(0.0, min(s[-1], 5000.0) + spacing_m, spacing_m)
    return np.stack([np.interp(grid, s, line_m[:, 0]), np.interp(grid, s, line_m[:, 1])], axis=1), grid


def _offset(line_m: np.ndarray, by_m: float) -> np.ndarray:
    """The polyline shifted ``by_m`` along its left-hand normal (towards +y for a lane along +x)."""
    tangent = np.gradient(line_m, axis=0)
    tangent /= np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-9)
    return line_m + by_m * np.stack([-tangent[:, 1], tangent[:, 0]], axis=1)


@dataclass(frozen=True, eq=False)
class RoadArt:
    """A lane's outline, sampled once per episode: its two edges and which edge points are dashed."""

    left_m: np.ndarray
    right_m: np.ndarray
    dashed_left: np.ndarray
    inner_left: bool
    outer_right: bool


def road_art(lanes: tuple[Lane, ...]) -> list[RoadArt]:
    """Edges of every lane; the edge towards a neighbour in the same segment is drawn dashed."""
    out = []
    places = {(lane.segment, lane.index_in_segment) for lane in lanes}
    for lane in lanes:
        centre, s = _resample(lane.centerline_m)
        half = lane.width_m / 2
        out.append(RoadArt(_offset(centre, -half), _offset(centre, half), (s % (DASH_M + GAP_M)) < DASH_M,
                           lane.index_in_segment > 0,
                           (lane.segment, lane.index_in_segment + 1) not in places))  # fmt: skip
    return out


def _visible(points_px: np.ndarray, height_px: int) -> np.ndarray:
    x, y = points_px[:, 0], points_px[:, 1]
    return (x > -40) & (x < WIDTH_PX + 40) & (y > -40) & (y < height_px + 40)


def _box(center: np.ndarray, heading: float, length: float, width: float) -> np.ndarray:
    c, s = np.cos(heading), np.sin(heading)
    corners = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]]) * [length / 2, width / 2]
    return center + corners @ np.array([[c, s], [-s, c]])


def draw_frame(
    pose: Pose, track: Track, art: list[RoadArt], camera: Camera, *, label: str = ""
) -> np.ndarray:
    """One RGB frame ``(BAND_PX + camera.height_px, WIDTH_PX, 3)`` uint8."""
    height = BAND_PX + camera.height_px
    image = Image.new("RGB", (WIDTH_PX, height), GRASS)
    draw = ImageDraw.Draw(image)
    camera_x = float(pose.position_m[0, 0])
    step = min(pose.step, len(track.drivers) - 1)
    expert = step >= 0 and track.drivers[step] == "expert"
    takeover = expert and track.reasons[step] != MIXING
    for lane in art:
        outline = np.concatenate([to_screen(lane.left_m, camera_x, camera),
                                  to_screen(lane.right_m[::-1], camera_x, camera)])  # fmt: skip
        keep = _visible(outline, height)
        if keep.sum() >= 3:
            draw.polygon([tuple(p) for p in outline[keep]], fill=TAKEOVER if takeover else ROAD)
    for lane in art:
        left, right = to_screen(lane.left_m, camera_x, camera), to_screen(lane.right_m, camera_x, camera)
        edges = [(left, lane.dashed_left if lane.inner_left else None)] + [(right, None)] * lane.outer_right
        for edge, dashed in edges:
            keep = _visible(edge, height) if dashed is None else _visible(edge, height) & dashed
            pts = edge[keep]
            if dashed is None and len(pts) >= 2:
                draw.line([tuple(p) for p in pts], fill=EDGE, width=1)
            elif dashed is not None:
                runs = np.split(
                    np.arange(len(edge))[keep], np.where(np.diff(np.arange(len(edge))[keep]) > 1)[0] + 1
                )
                for run in runs:
                    if len(run) >= 2:
                        draw.line([tuple(edge[run[0]]), tuple(edge[run[-1]])], fill=DASH, width=1)
    for row in range(len(pose.heading_rad) - 1, -1, -1):  # the ego last, on top
        box = to_screen(_box(pose.position_m[row], pose.heading_rad[row], pose.length_m[row],
                             pose.width_m[row]), camera_x, camera)  # fmt: skip
        colour = CRASHED if pose.crashed[row] else (EGO_EXPERT if expert else EGO) if row == 0 else OTHER
        draw.polygon([tuple(p) for p in box], fill=colour, outline=(0, 0, 0))
    crash = pose.final and track.collided
    if crash:
        x, y = to_screen(pose.position_m[:1], camera_x, camera)[0]
        for d in (-1, 1):
            draw.line([(x - 9, y - 9 * d), (x + 9, y + 9 * d)], fill=ALARM, width=3)
    draw.rectangle([0, 0, WIDTH_PX, BAND_PX - 1], fill=BAND)
    draw.text((3, 2), overlay_text(pose, track, label), fill=ALARM if crash else TEXT, font=_font())
    return np.asarray(image)


def overlay_text(pose: Pose, track: Track, label: str = "") -> str:
    """``BC | t 12.4 s | 24.3 m/s | FASTER | student drives``; ``expert drives (takeover: low_ttc)``; ``CRASH``."""
    step = min(pose.step, len(track.actions) - 1)
    parts = [label] if label else []
    parts += [f"t {pose.time_s:4.1f} s", f"{pose.ego_speed_mps:4.1f} m/s"]
    if step >= 0:
        who = track.drivers[step]
        reason = track.reasons[step]
        why = "" if not reason else " (beta mixing)" if reason == MIXING else f" (takeover: {reason})"
        parts += [track.actions[step], f"{who} drives{why}"]
    if pose.final:
        parts.append("CRASH" if track.collided else "end")
    return " | ".join(parts)


def _font() -> ImageFont.ImageFont:
    return ImageFont.load_default(size=11)


def frames(track: Track, *, label: str = "") -> list[np.ndarray]:
    """Every frame of the episode at the simulation rate, drawn with one camera."""
    camera, art = camera_for(track.lanes), road_art(track.lanes)
    return [draw_frame(p, track, art, camera, label=label) for p in poses(track)]


def frame_ms(track: Track) -> float:
    """Display time of one frame [ms]: real time at the simulation rate."""
    return 1000.0 * track.decision_dt_s / track.substeps
