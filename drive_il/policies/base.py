"""What a policy is to the runner: something that maps an observation to an action."""

from __future__ import annotations

import abc
import enum
from typing import Any

from drive_il.sim.actions import Action
from drive_il.sim.backend import EgoDriver


class Observes(enum.Enum):
    """Which view of the world the runner hands to :meth:`Policy.act`."""

    SENSOR = "sensor"
    """The scenario's cheap student sensor: a float32 array (students)."""
    WORLD = "world"
    """The privileged :class:`~drive_il.sim.world.World` (the expert)."""
    SENSOR_AND_WORLD = "sensor_and_world"
    """Both, as ``(array, World)``: a student-expert mixture (DAgger) that needs each."""
    SENSOR_AND_SIMULATOR = "sensor_and_simulator"
    """The sensor array and the live backend, as ``(array, Backend)``: AggreVaTe's roll-in driver,
    which acts as a student and clones the simulator to estimate the expert's cost-to-go."""
    SIMULATOR = "simulator"
    """The live :class:`~drive_il.sim.backend.Backend`, to clone and search (brute-force references only)."""
    NOTHING = "nothing"
    """The simulator drives the ego itself; ``act`` is never called (the autopilot)."""


class Driver(enum.StrEnum):
    """Who produced the executed action of a step (recorded in every log)."""

    STUDENT = "student"
    EXPERT = "expert"
    NATIVE = "native"
    """The simulator's own driver model (the autopilot)."""
    REFERENCE = "reference"
    """A search-based reference that uses the simulator itself (lookahead)."""


class Policy(abc.ABC):
    """A driver for the ego. Stateless across episodes except through :meth:`reset`."""

    name: str
    observes: Observes = Observes.SENSOR
    role: Driver = Driver.STUDENT

    def control(self) -> tuple[Driver, str]:
        """Who drove the last step and why; mixtures (DAgger with takeover) override it."""
        return self.role, ""

    @property
    def driver(self) -> EgoDriver:
        return EgoDriver.NATIVE if self.observes is Observes.NOTHING else EgoDriver.EXTERNAL

    def reset(self, *, seed: int) -> None:  # noqa: B027  (optional hook, most policies keep no state)
        """Start of an episode; ``seed`` seeds any randomness the policy uses."""

    @abc.abstractmethod
    def act(self, observation: Any) -> Action:
        """The action for this decision step."""
