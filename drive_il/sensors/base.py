"""The student-sensor interface and the ego-frame geometry the sensors share.

A student sensor turns the privileged :class:`~drive_il.sim.world.World` into
the fixed-shape float32 array a learned policy sees. Sensors read only
``World`` (never the simulator), so they behave identically on every backend
and can be tested on hand-built worlds.

Ego frame: origin at the ego's centre, x along the ego heading, y the world's
+y axis rotated with the ego (90 degrees counter-clockwise from x in the world
frame's own orientation). On highway-env's road, whose y axis grows to the
right of the driving direction, +y is therefore the ego's right, the same side
that a positive ``lateral_offset_m`` points to.
"""

from __future__ import annotations

import abc
import collections
from typing import Any

import numpy as np
from pydantic import BaseModel

from drive_il.sensors.spec import FeatureSpec
from drive_il.sim.geometry import relative_to_ego, rotate_to_frame, wrap_angle
from drive_il.sim.world import EGO_INDEX, World

__all__ = ["Sensor", "config_params", "others_in_ego_frame", "rotate_to_frame", "wrap_angle"]


def others_in_ego_frame(world: World) -> tuple[np.ndarray, np.ndarray]:
    """Positions and velocities of every vehicle but the ego, relative to the ego, in the ego frame.

    Returns:
        ``(dpos_m, dvel_mps)``, each ``(N-1, 2)`` float64, rows in ``world.vehicles`` order with the
        ego's row removed (see :func:`drive_il.sim.geometry.relative_to_ego`).
    """
    others = np.arange(len(world.vehicles)) != EGO_INDEX
    dpos, dvel = relative_to_ego(world)
    return dpos[others], dvel[others]


def config_params(config: BaseModel) -> dict[str, Any]:
    """A sensor config's settings as JSON-safe values for :attr:`FeatureSpec.params`.

    Every field but the ``type`` tag (which :attr:`FeatureSpec.sensor` already holds) is a
    setting, so a spec changes whenever anything that shapes the measurements does.
    """
    return config.model_dump(mode="json", exclude={"type"})


class Sensor(abc.ABC):
    """A student sensor: ``World`` in, float32 array of shape :attr:`spec.shape` out.

    Use: :meth:`reset` at the start of every episode, then :meth:`observe` once per
    decision step, in order. Sensors are stateful (latency buffers) and draw all
    randomness from the generator given to :meth:`reset`, never from global state,
    so a seeded episode is reproducible.
    """

    def __init__(self) -> None:
        self._rng: np.random.Generator | None = None

    @property
    @abc.abstractmethod
    def spec(self) -> FeatureSpec:
        """Names, units, shape and settings of :meth:`observe`'s output."""

    def reset(self, rng: np.random.Generator) -> None:
        """Start an episode: drop any buffered measurements and draw noise from ``rng`` from now on."""
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"reset() needs a numpy.random.Generator, got {type(rng).__name__}")
        self._rng = rng
        self._clear()

    @abc.abstractmethod
    def observe(self, world: World) -> np.ndarray:
        """The measurement for this decision step: float32, shape ``spec.shape``."""

    def _clear(self) -> None:  # noqa: B027 - a hook, deliberately a no-op for stateless sensors
        """Forget per-episode state; sensors with buffers override this."""

    @property
    def rng(self) -> np.random.Generator:
        """The episode's generator; an error before the first :meth:`reset`."""
        return self._require_rng()

    def _require_rng(self) -> np.random.Generator:
        """The episode's generator, refusing to go on before :meth:`reset`.

        Deterministic sensors call it too, so that no sensor observes an episode it was
        not reset for and sensors stay interchangeable.
        """
        if self._rng is None:
            raise RuntimeError(f"{type(self).__name__}.reset(rng) must be called before observe()")
        return self._rng


class DelayedSensor(Sensor):
    """A sensor whose measurements arrive ``latency_steps`` decisions late, as a delayed tracker's do.

    :meth:`observe` at step t returns the measurement made at step t - L (the first one during the
    first L steps). Subclasses implement :meth:`_measure` (one measurement now, drawing from ``rng``)
    and set :attr:`spec`.
    """

    def __init__(self, latency_steps: int) -> None:
        super().__init__()
        self._buffer: collections.deque[np.ndarray] = collections.deque(maxlen=latency_steps + 1)

    def _clear(self) -> None:
        self._buffer.clear()

    def observe(self, world: World) -> np.ndarray:
        self._buffer.append(self._measure(world, self.rng))
        return self._buffer[0].copy()

    @abc.abstractmethod
    def _measure(self, world: World, rng: np.random.Generator) -> np.ndarray:
        """One measurement of ``world`` now, without latency."""
