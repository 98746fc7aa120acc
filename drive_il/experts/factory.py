"""The privileged expert a scenario calls for: the one place that chooses it."""

from __future__ import annotations

from drive_il.config import ActionSpace, Scenario
from drive_il.experts.expert import Expert
from drive_il.experts.lane_keeping import LaneKeepingExpert
from drive_il.policies.base import Policy


def make_expert(scenario: Scenario) -> Policy:
    """The planner expert (:class:`Expert`), or, when the scenario only steers, the lane keeper.

    A steering-only scenario (``action.longitudinal: false``) has no traffic to plan around and
    no speed to choose: its expert is pure pursuit on the exact lane (:mod:`.lane_keeping`).
    """
    action = scenario.action
    if action.space is ActionSpace.CONTINUOUS and not action.longitudinal:
        return LaneKeepingExpert.for_scenario(scenario)
    return Expert.for_scenario(scenario)
