"""Drawing animation frames from :mod:`.animation` poses: a fixed camera and an overlay.

The camera (:mod:`.camera`) follows the ego *along* the road but never sideways with it, so the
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
from drive_il.recording.camera import BAND_PX, WIDTH_PX, Camera, camera_for, frame_centres, to_screen
from drive_il.sim.lane_geometry import arc_lengths
from drive_il.sim.world import Lane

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


def _resample(line_m: np.ndarray, spacing_m: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Points every ``spacing_m`` along a polyline and their arc length [m]; an unbounded lane is cut at 5 km."""
    s = arc_lengths(line_m)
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
    pose: Pose,
    track: Track,
    art: list[RoadArt],
    camera: Camera,
    *,
    centre_m: np.ndarray | None = None,
    label: str = "",
) -> np.ndarray:
    """One RGB frame ``(BAND_PX + camera.height_px, WIDTH_PX, 3)`` uint8, centred on ``centre_m`` [m] (default:
    the ego, whose y the fixed mode ignores)."""
    height = BAND_PX + camera.height_px
    image = Image.new("RGB", (WIDTH_PX, height), GRASS)
    draw = ImageDraw.Draw(image)
    centre = pose.position_m[0] if centre_m is None else centre_m
    step = min(pose.step, len(track.drivers) - 1)
    expert = step >= 0 and track.drivers[step] == "expert"
    takeover = expert and track.reasons[step] != MIXING
    screen = [
        (to_screen(lane.left_m, centre, camera), to_screen(lane.right_m, centre, camera)) for lane in art
    ]
    for left, right in screen:  # every road surface first, so no lane covers another's markings
        outline = np.concatenate([left, right[::-1]])
        keep = _visible(outline, height)
        if keep.sum() >= 3:
            draw.polygon([tuple(p) for p in outline[keep]], fill=TAKEOVER if takeover else ROAD)
    for lane, (left, right) in zip(art, screen, strict=True):
        edges = [(left, lane.dashed_left if lane.inner_left else None)] + [(right, None)] * lane.outer_right
        for edge, dashed in edges:
            keep = _visible(edge, height) if dashed is None else _visible(edge, height) & dashed
            pts = edge[keep]
            if dashed is None and len(pts) >= 2:
                draw.line([tuple(p) for p in pts], fill=EDGE, width=1)
            elif dashed is not None:
                shown = np.flatnonzero(keep)
                runs = np.split(shown, np.flatnonzero(np.diff(shown) > 1) + 1)
                for run in runs:
                    if len(run) >= 2:
                        draw.line([tuple(edge[run[0]]), tuple(edge[run[-1]])], fill=DASH, width=1)
    for row in range(len(pose.heading_rad) - 1, -1, -1):  # the ego last, on top
        box = to_screen(_box(pose.position_m[row], pose.heading_rad[row], pose.length_m[row],
                             pose.width_m[row]), centre, camera)  # fmt: skip
        colour = CRASHED if pose.crashed[row] else (EGO_EXPERT if expert else EGO) if row == 0 else OTHER
        draw.polygon([tuple(p) for p in box], fill=colour, outline=(0, 0, 0))
    crash = pose.final and track.collided
    if crash:
        x, y = to_screen(pose.position_m[:1], centre, camera)[0]
        for d in (-1, 1):
            draw.line([(x - 9, y - 9 * d), (x + 9, y + 9 * d)], fill=ALARM, width=3)
    draw.rectangle([0, 0, WIDTH_PX, BAND_PX - 1], fill=BAND)
    draw.multiline_text((3, 1), overlay_text(pose, track, label), fill=ALARM if crash else TEXT, font=_font(),
                        spacing=1)  # fmt: skip
    return np.asarray(image)


def overlay_text(pose: Pose, track: Track, label: str = "") -> str:
    """Two lines: ``BC | t 12.4 s | 24.3 m/s``, then ``FASTER | student drives``, ``... (takeover: low_ttc)``,
    ``... | CRASH`` on a collision's last frame."""
    step = min(pose.step, len(track.actions) - 1)
    first = ([label] if label else []) + [f"t {pose.time_s:4.1f} s", f"{pose.ego_speed_mps:4.1f} m/s"]
    second = []
    if step >= 0:
        who = track.drivers[step]
        reason = track.reasons[step]
        why = "" if not reason else " (beta mixing)" if reason == MIXING else f" (takeover: {reason})"
        second += [track.actions[step], f"{who} drives{why}"]
    if pose.final:
        second.append("CRASH" if track.collided else "end")
    return " | ".join(first) + "\n" + " | ".join(second)


def _font() -> ImageFont.ImageFont:
    return ImageFont.load_default(size=11)


def frames(track: Track, *, label: str = "") -> list[np.ndarray]:
    """Every frame of the episode at the simulation rate, drawn with one camera."""
    camera, art = camera_for(track.lanes), road_art(track.lanes)
    centres = frame_centres(track, camera)
    return [draw_frame(p, track, art, camera, centre_m=c, label=label)
            for p, c in zip(poses(track), centres, strict=True)]  # fmt: skip


def frame_ms(track: Track) -> float:
    """Display time of one frame [ms]: real time at the simulation rate."""
    return 1000.0 * track.decision_dt_s / track.substeps
