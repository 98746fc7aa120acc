"""An object-list sensor: ego odometry plus the K nearest vehicles, noisy, lossy and late.

It models what a cheap radar/camera tracker delivers: relative positions and
velocities of the nearby vehicles only, with Gaussian measurement noise,
missed detections and a fixed processing delay.
"""

from __future__ import annotations

import numpy as np

from drive_il.config import KinematicsSensorConfig, SensorKind
from drive_il.sensors.base import DelayedSensor, config_params, others_in_ego_frame, wrap_angle
from drive_il.sensors.spec import FeatureSpec
from drive_il.sim.world import EGO_INDEX, World

EGO_COLUMNS = ("lanes_left", "speed_mps", "lateral_offset_m", "heading_error_rad", "lanes_right")
EGO_UNITS = ("lanes", "m/s", "m", "rad", "lanes")
OTHER_COLUMNS = ("presence", "dx_m", "dy_m", "dvx_mps", "dvy_mps")
OTHER_UNITS = ("1", "m", "m", "m/s", "m/s")
FEATURES = len(OTHER_COLUMNS)
"""F, the columns of every row."""


def lanes_beside(world: World) -> tuple[int, int]:
    """Lanes of the ego's road segment on its left (lower index) and on its right (higher index)."""
    lane_id = int(world.vehicles.lane_id[EGO_INDEX])
    if lane_id < 0:
        return 0, 0
    own = world.lanes[lane_id]
    indices = [lane.index_in_segment for lane in world.lanes if lane.segment == own.segment]
    return sum(i < own.index_in_segment for i in indices), sum(i > own.index_in_segment for i in indices)


def nearest_visible(distance_m: np.ndarray, visible: np.ndarray, range_m: float, k: int) -> np.ndarray:
    """Indices of at most ``k`` visible entries with ``distance_m <= range_m``, nearest first.

    Ties keep the input order (a stable sort), so the selection is deterministic.
    """
    candidates = np.flatnonzero(visible & (distance_m <= range_m))
    order = np.argsort(distance_m[candidates], kind="stable")
    return candidates[order][:k]


class KinematicsSensor(DelayedSensor):
    """Ego odometry and the K nearest other vehicles in range, in the ego frame.

    Output: float32 ``(1 + K, 5)``.

    * Row 0, the ego: ``lanes_left`` (lanes beside the ego's on its left, as a lane-marking camera
      tells them), ``speed_mps`` (+ velocity noise),
      ``lateral_offset_m`` (the ego's offset from its lane centre, + position noise; positive
      to the lane's right in highway-env), ``heading_error_rad`` (ego heading minus lane
      heading, wrapped to ``[-pi, pi)``, noise-free), ``lanes_right`` (lanes on its right).
    * Rows 1..K, other vehicles, nearest first by true centre distance: ``presence`` (1),
      ``dx_m``, ``dy_m`` (centre offset, + position noise), ``dvx_mps``, ``dvy_mps`` (velocity
      difference other minus ego, + velocity noise), all in the ego frame of
      :mod:`drive_il.sensors.base` (x forward along the ego heading, y the world's +y rotated
      with the ego). Rows without a vehicle are all zeros, ``presence`` 0 included.

    Each step every other vehicle within ``range_m`` is missed with probability ``dropout``
    before the K nearest are chosen, so a missed vehicle frees its row for the next one.
    With ``latency_steps`` L, :meth:`observe` at step t returns the measurement made at step
    t - L (the first measurement during the first L steps), as a delayed tracker would.

    Random draws per step, always made and always in this order so that a seeded episode
    is reproducible whatever the settings: 2 normals (ego speed, lateral offset), one
    uniform per other vehicle (dropout), ``K x 4`` normals (dx, dy, dvx, dvy per row).
    """

    def __init__(self, config: KinematicsSensorConfig | None = None) -> None:
        config = config if config is not None else KinematicsSensorConfig()
        super().__init__(config.latency_steps)
        self.config = config
        self._spec = self._make_spec(self.config)

    @staticmethod
    def _make_spec(config: KinematicsSensorConfig) -> FeatureSpec:
        names = [f"ego.{c}" for c in EGO_COLUMNS]
        units = list(EGO_UNITS)
        for k in range(1, config.vehicles + 1):
            names += [f"veh{k}.{c}" for c in OTHER_COLUMNS]
            units += OTHER_UNITS
        return FeatureSpec(
            names=tuple(names),
            units=tuple(units),
            shape=(1 + config.vehicles, FEATURES),
            sensor=SensorKind.KINEMATICS.value,
            params=tuple(config_params(config).items()),
        )

    @property
    def spec(self) -> FeatureSpec:
        return self._spec

    def _measure(self, world: World, rng: np.random.Generator) -> np.ndarray:
        """One noisy, lossy measurement of ``world`` now, without latency; float32 ``(1 + K, 5)``."""
        cfg = self.config
        v = world.vehicles
        ego_noise = rng.standard_normal(2)
        dpos, dvel = others_in_ego_frame(world)
        visible = rng.random(len(dpos)) >= cfg.dropout
        row_noise = rng.standard_normal((cfg.vehicles, 4))

        out = np.zeros(self._spec.shape, dtype=np.float64)
        out[0, 0], out[0, 4] = lanes_beside(world)
        out[0, 1] = v.speed_mps[EGO_INDEX] + cfg.velocity_noise_mps * ego_noise[0]
        out[0, 2] = v.lateral_offset_m[EGO_INDEX] + cfg.position_noise_m * ego_noise[1]
        out[0, 3] = wrap_angle(v.heading_rad[EGO_INDEX] - v.lane_heading_rad[EGO_INDEX])

        chosen = nearest_visible(np.hypot(dpos[:, 0], dpos[:, 1]), visible, cfg.range_m, cfg.vehicles)
        rows = slice(1, 1 + len(chosen))
        out[rows, 0] = 1.0
        out[rows, 1:3] = dpos[chosen] + cfg.position_noise_m * row_noise[: len(chosen), :2]
        out[rows, 3:5] = dvel[chosen] + cfg.velocity_noise_mps * row_noise[: len(chosen), 2:]
        return out.astype(np.float32)
