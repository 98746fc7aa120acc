"""The reference driver: the simulator's own traffic model drives the ego.

In highway-env this is IDM (car following) with MOBIL (lane changes), the same
model every other vehicle uses, so the autopilot row of a report shows how the
surrounding traffic itself would do in the ego's seat.
"""

from __future__ import annotations

from drive_il.policies.base import Observes, Policy
from drive_il.rollout.decision import Decision, Driver


class Autopilot(Policy):
    name = "autopilot"
    observes = Observes.NOTHING

    def choose(self, observation: object) -> Decision:
        return Decision(action=None, driver=Driver.NATIVE)

    def decide(self, observation: object) -> Decision:
        """Untimed: the simulator decides inside its own step, so there is nothing to time (NaN ms)."""
        return self.choose(observation)
