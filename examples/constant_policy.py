"""A policy from outside drive-il, evaluated by drive-il's runner: ``drive-il eval highway --policy examples.constant_policy:make``.

It keeps its lane and speed (IDLE) whatever it sees: a floor any learner should beat. A factory is a
module-level function ``scenario -> Policy``, so that process-pool workers can import it by name.
"""

from __future__ import annotations

from drive_il.config import Scenario
from drive_il.policies.base import Observes, Policy
from drive_il.rollout.decision import Decision, Driver
from drive_il.sim.actions import MetaAction


class KeepLane(Policy):
    name = "keep-lane"
    observes = Observes.SENSOR

    def choose(self, observation) -> Decision:
        return Decision(action=MetaAction.IDLE, driver=Driver.STUDENT)


def make(scenario: Scenario) -> Policy:
    return KeepLane()
