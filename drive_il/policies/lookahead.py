"""A brute-force reference driver that searches the simulator itself.

At every decision it clones the live backend once per meta-action, holds that
action for a few decision steps and keeps the one with the best summed reward,
ruling out any action whose roll-out collides. Because it uses the simulator as
a perfect model of the future (every other vehicle's exact behaviour and
random draws included), which the expert is not allowed to do, it is only a
reference point for the expert benchmark: roughly how good a short-horizon
search can get, and at what cost per decision. It is never a teacher.
"""

from __future__ import annotations

from drive_il.config import Scenario
from drive_il.errors import PolicyError
from drive_il.policies.base import Observes, Policy
from drive_il.rollout.decision import Decision, Driver
from drive_il.sim.actions import ActionSpace, MetaAction
from drive_il.sim.backend import Backend, EventKind

COLLISION_PENALTY = -1e9
"""Added to a roll-out's reward when it collides: ruled out, yet the least bad still wins if all collide."""

PREFERENCE = (
    MetaAction.IDLE,
    MetaAction.FASTER,
    MetaAction.LANE_LEFT,
    MetaAction.LANE_RIGHT,
    MetaAction.SLOWER,
)
"""Tie-break order among equally valued actions.

A fixed order keeps the policy deterministic; keeping the lane first (and
speeding up before changing lanes) avoids weaving when the horizon cannot tell
the options apart.
"""


def _refuse(space: ActionSpace) -> PolicyError:
    return PolicyError(
        f"--policy lookahead: searches the {ActionSpace.DISCRETE_META.value} meta-actions only; "
        f"this scenario's action space is {space.value}"
    )


class LookaheadPolicy(Policy):
    """Try every meta-action on a clone of the simulator for ``depth_steps`` decisions; take the best."""

    name = "lookahead"
    observes = Observes.SIMULATOR

    def __init__(self, *, depth_steps: int = 4) -> None:
        if depth_steps < 1:
            raise PolicyError(f"--policy lookahead: depth_steps must be at least 1, got {depth_steps}")
        self.depth_steps = depth_steps

    @classmethod
    def for_scenario(cls, scenario: Scenario, *, depth_steps: int = 4) -> LookaheadPolicy:
        """The policy for ``scenario``; continuous scenarios are a :class:`PolicyError` (nothing to enumerate)."""
        if scenario.action.space is not ActionSpace.DISCRETE_META:
            raise _refuse(scenario.action.space)
        return cls(depth_steps=depth_steps)

    def choose(self, observation: Backend) -> Decision:
        """The best action on ``observation``, the live backend, which is only cloned, never stepped."""
        if observation.action_space is not ActionSpace.DISCRETE_META:
            raise _refuse(observation.action_space)
        values = {action: self.value(observation, action) for action in MetaAction}
        best = max(PREFERENCE, key=values.__getitem__)  # max keeps the first of equal values
        return Decision(action=best, driver=Driver.REFERENCE)

    def value(self, backend: Backend, action: MetaAction) -> float:
        """Summed reward of holding ``action`` for ``depth_steps`` decisions on a clone of ``backend``."""
        twin = backend.clone()
        total, collided = 0.0, False
        for _ in range(self.depth_steps):
            result = twin.step(action)
            total += result.reward
            collided = collided or any(e.kind is EventKind.COLLISION for e in result.events)
            if result.done:
                break
        return total + COLLISION_PENALTY if collided else total
