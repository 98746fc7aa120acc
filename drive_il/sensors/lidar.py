"""A 2-D lidar: evenly spaced rays from the ego centre, each returning the range to the first vehicle hit.

Unlike the object list it reports no identities or velocities, and nearer
vehicles shadow farther ones, which is what a policy on a real range sensor
has to cope with.
"""

from __future__ import annotations

import numpy as np

from drive_il.config import LidarSensorConfig, SensorKind
from drive_il.sensors.base import Sensor, config_params
from drive_il.sensors.spec import FeatureSpec
from drive_il.sim.world import EGO_INDEX, World


def beam_angles(heading_rad: float, beams: int) -> np.ndarray:
    """``(beams,)`` world-frame ray angles [rad]: ``heading + 2*pi*i/beams``, beam 0 straight ahead."""
    return heading_rad + 2.0 * np.pi * np.arange(beams) / beams


def ray_box_distances(
    origin_m: np.ndarray,
    angles_rad: np.ndarray,
    centres_m: np.ndarray,
    headings_rad: np.ndarray,
    half_extents_m: np.ndarray,
) -> np.ndarray:
    """Distance along every ray to every oriented rectangle, by the slab test in each box's frame.

    Args:
        origin_m: ``(2,)`` common origin of the rays [m].
        angles_rad: ``(B,)`` world-frame ray directions [rad].
        centres_m: ``(M, 2)`` rectangle centres [m].
        headings_rad: ``(M,)`` rectangle orientations (the length axis) [rad].
        half_extents_m: ``(M, 2)`` half length and half width [m].

    Returns:
        ``(B, M)`` float64 distance [m] from the origin to the rectangle's boundary along
        the ray, 0 when the origin lies inside it, ``inf`` when the ray misses it.
    """
    c, s = np.cos(headings_rad), np.sin(headings_rad)
    rel = origin_m[None, :] - centres_m
    origin_local = np.stack([c * rel[:, 0] + s * rel[:, 1], -s * rel[:, 0] + c * rel[:, 1]], axis=-1)
    phi = angles_rad[:, None] - headings_rad[None, :]
    direction = np.stack([np.cos(phi), np.sin(phi)], axis=-1)
    o = np.broadcast_to(origin_local[None], direction.shape)
    half = np.broadcast_to(half_extents_m[None], direction.shape)

    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (-half - o) / direction
        t2 = (half - o) / direction
    parallel = direction == 0.0
    within = np.abs(o) <= half
    lo = np.where(parallel, np.where(within, -np.inf, np.inf), np.minimum(t1, t2))
    hi = np.where(parallel, np.where(within, np.inf, -np.inf), np.maximum(t1, t2))
    t_near, t_far = lo.max(axis=-1), hi.min(axis=-1)
    hit = (t_near <= t_far) & (t_far >= 0.0)
    return np.where(hit, np.maximum(t_near, 0.0), np.inf)


class LidarSensor(Sensor):
    """``beams`` range readings around the ego, float32 ``(beams,)`` [m].

    Beam ``i`` leaves the ego centre at angle ``ego_heading + 2*pi*i/beams`` in the world
    frame: beam 0 points straight ahead and the index grows counter-clockwise in the
    world frame's orientation (towards the ego's right on highway-env's y-down road).
    Each beam returns the distance to the nearest other vehicle's oriented rectangle
    (``position_m``, ``heading_rad``, ``length_m``, ``width_m``) it crosses, ``range_m``
    when none lies within range, plus Gaussian noise of sigma ``range_noise_m``, the result
    clipped to ``[0, range_m]``. The ego's own body is ignored.

    Random draws per step: ``beams`` normals, always, in beam order.
    """

    def __init__(self, config: LidarSensorConfig | None = None) -> None:
        super().__init__()
        self.config = config if config is not None else LidarSensorConfig()
        self._spec = FeatureSpec(
            names=tuple(f"beam{i:02d}.range_m" for i in range(self.config.beams)),
            units=("m",) * self.config.beams,
            shape=(self.config.beams,),
            sensor=SensorKind.LIDAR.value,
            params=tuple(config_params(self.config).items()),
        )

    @property
    def spec(self) -> FeatureSpec:
        return self._spec

    def observe(self, world: World) -> np.ndarray:
        cfg = self.config
        noise = self.rng.standard_normal(cfg.beams)
        v = world.vehicles
        others = np.arange(len(v)) != EGO_INDEX
        distances = ray_box_distances(
            v.position_m[EGO_INDEX],
            beam_angles(float(v.heading_rad[EGO_INDEX]), cfg.beams),
            v.position_m[others],
            v.heading_rad[others],
            0.5 * np.stack([v.length_m[others], v.width_m[others]], axis=-1),
        )
        ranges = np.minimum(distances.min(axis=1, initial=np.inf), cfg.range_m)
        return np.clip(ranges + cfg.range_noise_m * noise, 0.0, cfg.range_m).astype(np.float32)
