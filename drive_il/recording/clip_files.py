"""Animated GIFs and crash thumbnails from logged episodes (:mod:`.animation`, :mod:`.drawing`).

Every function takes :class:`~drive_il.recording.animation.Track` objects read from MCAP logs: the
report's pictures come from the logs on disk, never from a second, unlogged drive.
"""

from __future__ import annotations

import io

import numpy as np

from drive_il.recording.animation import Track, pose_at
from drive_il.recording.camera import camera_for, frame_centres
from drive_il.recording.drawing import HOLD_S, PALETTE, draw_frame, frame_ms, frames, road_art

SEPARATOR_PX = 3


def durations_ms(n_frames: int, frame_ms: float) -> list[int]:
    """Per-frame display times [ms]: ``frame_ms`` each, the last held :data:`HOLD_S` (GIFs count in 10 ms)."""
    step = max(10, round(frame_ms / 10) * 10)
    return [step] * (n_frames - 1) + [max(step, round(HOLD_S * 1000))] if n_frames else []


def gif_bytes(pictures: list[np.ndarray], duration_ms: list[int]) -> bytes:
    """An animated GIF, every frame mapped to :data:`~.drawing.PALETTE` without dithering.

    A fixed palette is six times faster than letting the encoder quantise each frame, and smaller.
    """
    from PIL import Image

    palette = Image.new("P", (1, 1))
    flat = [c for rgb in PALETTE for c in rgb]
    palette.putpalette(flat + [0] * (768 - len(flat)))
    images = [Image.fromarray(p).quantize(palette=palette, dither=Image.Dither.NONE) for p in pictures]
    buffer = io.BytesIO()
    images[0].save(
        buffer, format="GIF", save_all=True, append_images=images[1:], duration=duration_ms, loop=0
    )
    return buffer.getvalue()


def episode_gif(track: Track, *, label: str = "") -> bytes:
    """The episode at the simulation rate, its last frame held."""
    pictures = frames(track, label=label)
    return gif_bytes(pictures, durations_ms(len(pictures), frame_ms(track)))


def stack(columns: list[list[np.ndarray]]) -> list[np.ndarray]:
    """Frame ``f`` of each sequence one above the other; a sequence that ended shows its last frame."""
    n = max(len(c) for c in columns)
    out = []
    for f in range(n):
        parts = []
        for c in columns:
            parts.append(c[min(f, len(c) - 1)])
            parts.append(np.full((SEPARATOR_PX, c[0].shape[1], 3), 255, np.uint8))
        out.append(np.concatenate(parts[:-1], axis=0))
    return out


def side_by_side_gif(tracks: list[Track], labels: list[str]) -> bytes:
    """Episodes of the same seed, one panel each, on one clock (same frame rate: same scenario)."""
    columns = [frames(t, label=label) for t, label in zip(tracks, labels, strict=True)]
    pictures = stack(columns)
    return gif_bytes(pictures, durations_ms(len(pictures), frame_ms(tracks[0])))


def last_frame_png(track: Track, *, label: str = "") -> bytes:
    """The terminal world (the crash marker on a collision), as a PNG thumbnail."""
    from PIL import Image

    last = len(track.worlds) - 1
    pose = pose_at(track.worlds[last], step=max(last - 1, 0), final=True)
    camera = camera_for(track.lanes)
    centre = frame_centres(track, camera)[-1]
    picture = draw_frame(pose, track, road_art(track.lanes), camera, centre_m=centre, label=label)
    buffer = io.BytesIO()
    Image.fromarray(picture).save(buffer, format="PNG", optimize=True)
    return buffer.getvalue()
