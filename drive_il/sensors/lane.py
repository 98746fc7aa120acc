"""A lane camera: where the ego is in its lane, and how the lane bends a little ahead.

The student's view in the lane-keeping scenario. The expert steers from the exact lane
geometry (every point of the centre line, :mod:`drive_il.experts.lane_keeping`); this sensor
gives a noisy offset and heading error and the lane's heading change at a few short preview
distances, which is what a camera's lane detector reports.
"""

from __future__ import annotations

import numpy as np

from drive_il.config import LaneSensorConfig, SensorKind
from drive_il.sensors.base import DelayedSensor, config_params
from drive_il.sensors.spec import FeatureSpec
from drive_il.sim.geometry import wrap_angle
from drive_il.sim.lane_geometry import point_and_heading
from drive_il.sim.world import EGO_INDEX, World


def lane_features(world: World, preview_m: tuple[float, ...]) -> np.ndarray:
    """Exact ``(3 + P,)``: lateral offset [m], heading error [rad], speed [m/s], heading change at each preview [rad].

    Offset follows ``lateral_offset_m``'s sign; the heading error is the ego's heading minus the
    lane's at the ego; a preview angle is the lane's heading ``d`` metres ahead minus the lane's
    heading at the ego (positive where the lane turns towards positive headings).
    """
    v = world.vehicles
    lane = world.lanes[int(v.lane_id[EGO_INDEX])]
    s = float(v.lane_longitudinal_m[EGO_INDEX])
    here = float(v.lane_heading_rad[EGO_INDEX])
    ahead = [point_and_heading(world.lanes, lane, s + d)[1] - here for d in preview_m]
    values = [
        float(v.lateral_offset_m[EGO_INDEX]),
        float(v.heading_rad[EGO_INDEX]) - here,
        float(v.speed_mps[EGO_INDEX]),
        *ahead,
    ]
    out = np.asarray(values, np.float64)
    out[1:2] = wrap_angle(out[1:2])
    out[3:] = wrap_angle(out[3:])
    return out


class LaneSensor(DelayedSensor):
    """float32 ``(3 + P,)``: :func:`lane_features` plus Gaussian noise, ``latency_steps`` decisions old.

    Random draws per step: ``3 + P`` normals, always, in feature order (speed's is drawn and unused).
    """

    def __init__(self, config: LaneSensorConfig | None = None) -> None:
        config = config if config is not None else LaneSensorConfig()
        super().__init__(config.latency_steps)
        self.config = config
        previews = tuple(f"lane_heading_change_{d:g}m" for d in self.config.preview_m)
        self._spec = FeatureSpec(
            names=("lateral_offset_m", "heading_error_rad", "speed_mps", *previews),
            units=("m", "rad", "m/s", *("rad",) * len(previews)),
            shape=(3 + len(previews),),
            sensor=SensorKind.LANE.value,
            params=tuple(config_params(self.config).items()),
        )
        self._sigma = np.array(
            [self.config.offset_noise_m, self.config.heading_noise_rad, 0.0]
            + [self.config.heading_noise_rad] * len(previews)
        )

    @property
    def spec(self) -> FeatureSpec:
        return self._spec

    def _measure(self, world: World, rng: np.random.Generator) -> np.ndarray:
        noise = rng.standard_normal(self._sigma.shape[0])
        return (lane_features(world, self.config.preview_m) + self._sigma * noise).astype(np.float32)
