"""The reference driver: the simulator's own traffic model drives the ego.

In highway-env this is IDM (car following) with MOBIL (lane changes), the same
model every other vehicle uses, so the autopilot row of a report shows how the
surrounding traffic itself would do in the ego's seat.
"""

from __future__ import annotations

from drive_il.policies.base import Driver, Observes, Policy
from drive_il.sim.actions import Action


class Autopilot(Policy):
    name = "autopilot"
    observes = Observes.NOTHING
    role = Driver.NATIVE

    def act(self, observation: object) -> Action:
        raise RuntimeError("the autopilot is driven by the simulator; the runner never calls act()")
