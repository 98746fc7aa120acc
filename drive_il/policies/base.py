"""What a policy is to the roll-out loop: something that maps an observation to a :class:`Decision`."""

from __future__ import annotations

import abc
import dataclasses
import enum
import time
from typing import Any

from drive_il.rollout.decision import Decision, Tally
from drive_il.sim.actions import Action
from drive_il.sim.backend import EgoDriver


class Observes(enum.Enum):
    """Which view of the world the roll-out loop hands to :meth:`Policy.decide`."""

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
    """The simulator drives the ego itself; its decision carries no action (the autopilot)."""


class Policy(abc.ABC):
    """A driver for the ego. Stateless across episodes except through :meth:`reset`.

    Subclasses implement :meth:`choose`; the loop calls :meth:`decide`, which times it, so that
    every policy's decision time is measured the same way (the contract: :mod:`drive_il.rollout.decision`).
    """

    name: str
    observes: Observes = Observes.SENSOR

    @property
    def driver(self) -> EgoDriver:
        return EgoDriver.NATIVE if self.observes is Observes.NOTHING else EgoDriver.EXTERNAL

    def reset(self, *, seed: int) -> None:  # noqa: B027  (optional hook, most policies keep no state)
        """Start of an episode; ``seed`` seeds any randomness the policy uses."""

    def decide(self, observation: Any) -> Decision:
        """This step's :class:`Decision`, with the wall time :meth:`choose` took [ms]."""
        start = time.perf_counter()
        decision = self.choose(observation)
        return dataclasses.replace(decision, decision_ms=(time.perf_counter() - start) * 1e3)

    @abc.abstractmethod
    def choose(self, observation: Any) -> Decision:
        """The decision for this step, untimed (:meth:`decide` times it)."""

    def act(self, observation: Any) -> Action | None:
        """Only the action: for callers that need nothing else (roll-outs on clones, benchmarks)."""
        return self.choose(observation).action

    def tally(self) -> Tally | None:
        """What the policy counted since it was built; None for policies that count nothing."""
        return None
