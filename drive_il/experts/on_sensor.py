"""The expert's planner on the student's information: the realizability gap seen from the expert's side.

:class:`ExpertOnSensor` plans exactly as the expert does, on the world the student's kinematics sensor
reveals (:func:`drive_il.sensors.revealed.reveal`): the K nearest cars within range, noisy, some missed,
their intentions unknown, a one-frame tracker to bridge a missed detection. It is never a teacher. Its
collisions against the expert's on the same seeds say how much of the expert's quality rests on what the
student cannot see, and :class:`~drive_il.sensors.revealed.Reveal` tells the limits apart
(``benchmarks/expert_on_sensor.py``). A student that crashes less than it has learned more than a
planner on its own inputs (with a one-frame tracker) makes of them; one that crashes more is short of what its inputs allow.

Its random draws come from their own stream of the episode seed, so the student's sensor draws, and every
other policy's, stay as they are. Latency is the sensor's: with ``latency_steps`` L it plans on the view
of L decisions ago.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from drive_il.config import KinematicsSensorConfig, Scenario
from drive_il.errors import PolicyError
from drive_il.experts.factory import make_expert
from drive_il.policies.base import Observes, Policy
from drive_il.rollout.decision import Decision, Driver
from drive_il.sensors.revealed import STUDENTS_VIEW, OneFrameTracker, Reveal, reveal
from drive_il.sim.world import World

NAME = "expert-on-sensor"
"""The policy's name: in the registry, in a job's evaluations and in its report."""
REVEAL_STREAM = 5
"""Index of the revealed view's RNG stream in the episode seed's SeedSequence (the sensor's is 1)."""


class ExpertOnSensor(Policy):
    """The expert, planning on what the student's sensor reveals of the world (module docstring)."""

    observes = Observes.WORLD

    def __init__(
        self,
        *,
        expert: Policy,
        sensor: KinematicsSensorConfig,
        decision_dt_s: float,
        what: Reveal = STUDENTS_VIEW,
    ) -> None:
        self.expert, self.sensor, self.what, self.name = expert, sensor, what, NAME
        self._tracker = OneFrameTracker(decision_dt_s=decision_dt_s)
        self._views: deque[World] = deque(maxlen=sensor.latency_steps + 1)
        self._rng = np.random.default_rng(0)

    def reset(self, *, seed: int) -> None:
        self.expert.reset(seed=seed)
        self._tracker.reset()
        self._views.clear()
        self._rng = np.random.default_rng(np.random.SeedSequence([int(seed), REVEAL_STREAM]))

    def choose(self, observation: World) -> Decision:
        view = reveal(observation, self.sensor, self._rng, what=self.what)
        if self.what.track:
            view = self._tracker.update(view)
        self._views.append(view)
        decision = self.expert.choose(self._views[0])  # the oldest kept: L decisions ago, once L are kept
        return Decision(action=decision.action, driver=Driver.EXPERT, label=decision.label)


def plans_on_sensor(scenario: Scenario) -> bool:
    """Whether :func:`make_expert_on_sensor` can drive ``scenario``: its student sensor is an object list."""
    return isinstance(scenario.sensor, KinematicsSensorConfig)


def make_expert_on_sensor(scenario: Scenario, *, what: Reveal = STUDENTS_VIEW) -> ExpertOnSensor:
    """The scenario's expert on its student sensor; refused unless that sensor is a kinematics object list."""
    if not plans_on_sensor(scenario):
        raise PolicyError(
            f"{NAME}: needs a kinematics sensor (an object list to plan on); "
            f"scenario {scenario.name} uses {scenario.sensor.type.value}"
        )
    return ExpertOnSensor(
        expert=make_expert(scenario),
        sensor=scenario.sensor,
        decision_dt_s=1.0 / scenario.timing.decision_hz,
        what=what,
    )
