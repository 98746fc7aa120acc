"""The expert's "sensor": the privileged ground truth itself."""

from __future__ import annotations

import numpy as np

from drive_il.sim.world import World


class PrivilegedSensor:
    """Hands the expert the :class:`~drive_il.sim.world.World` unchanged: every vehicle, exactly.

    Not a :class:`~drive_il.sensors.base.Sensor`, since its output is not an array and has no
    :class:`~drive_il.sensors.spec.FeatureSpec`; it has the same ``reset``/``observe`` calls so
    that an episode loop drives the expert and a student the same way.
    """

    def __init__(self) -> None:
        self._rng: np.random.Generator | None = None

    def reset(self, rng: np.random.Generator) -> None:
        """Start an episode. ``rng`` is kept for symmetry with the student sensors and never drawn from."""
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"reset() needs a numpy.random.Generator, got {type(rng).__name__}")
        self._rng = rng

    def observe(self, world: World) -> World:
        """``world`` itself, not a copy (``World`` is frozen)."""
        return world
