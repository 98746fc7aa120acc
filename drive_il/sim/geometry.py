"""Frame conventions shared by sensors, safety measures and (later) the planner."""

from __future__ import annotations

import numpy as np

from drive_il.sim.world import EGO_INDEX, World


def wrap_angle(angle_rad: np.ndarray | float) -> np.ndarray:
    """Angle(s) wrapped to ``[-pi, pi)`` [rad], so heading differences near +-pi stay small."""
    return (np.asarray(angle_rad) + np.pi) % (2.0 * np.pi) - np.pi


def rotate_to_frame(vectors: np.ndarray, heading_rad: float) -> np.ndarray:
    """World-frame ``(N, 2)`` vectors expressed in a frame whose x axis points along ``heading_rad``.

    This is the rotation by ``-heading_rad``; it applies to displacements and velocities alike.
    """
    c, s = np.cos(heading_rad), np.sin(heading_rad)
    x, y = vectors[:, 0], vectors[:, 1]
    return np.stack([c * x + s * y, -s * x + c * y], axis=1)


def relative_to_ego(world: World) -> tuple[np.ndarray, np.ndarray]:
    """Every vehicle's position and velocity relative to the ego, in the ego frame.

    Returns ``(dpos_m, dvel_mps)``, each ``(N, 2)`` float64 in ``world.vehicles`` order (the ego's
    row is zero): x along the ego heading, y the world's +y rotated with the ego; velocity
    differences are other minus ego.
    """
    v = world.vehicles
    heading = float(v.heading_rad[EGO_INDEX])
    velocity = v.velocity_mps
    dpos = rotate_to_frame(v.position_m - v.position_m[EGO_INDEX], heading)
    dvel = rotate_to_frame(velocity - velocity[EGO_INDEX], heading)
    return dpos, dvel
