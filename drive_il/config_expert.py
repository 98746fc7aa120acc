"""The expert section of a scenario: the planner's compute budget, cost weights, frame and safety margins."""

from __future__ import annotations

import enum
from typing import Annotated

from pydantic import Field, model_validator

from drive_il.config_seeds import _Frozen


class PlannerBudget(_Frozen):
    """How much computation the expert spends per decision: the cost/quality knob.

    Every sequence of ``depth`` meta-actions (5**depth candidates), each held for one
    decision interval (at least 1 s), then a reactive tail to the horizon. Continuous control
    plans the same manoeuvres over a 5 m/s speed grid and tracks the chosen one.
    """

    horizon_s: float = Field(default=8.0, gt=0, le=30, description="look-ahead [s]")
    step_s: float = Field(default=0.25, gt=0, le=2, description="prediction resolution [s]")
    depth: int = Field(default=3, ge=1, le=4, description="meta-actions planned ahead (discrete)")

    @model_validator(mode="after")
    def _resolution(self) -> PlannerBudget:
        if self.step_s > self.horizon_s:
            raise ValueError(f"step_s ({self.step_s}) must not exceed horizon_s ({self.horizon_s})")
        return self

    @property
    def steps(self) -> int:
        return max(1, round(self.horizon_s / self.step_s))


class CostWeights(_Frozen):
    """Weights of the planner's own shaping terms (each normalised to about [0, 1]).

    The task terms (collision, headway, speed = progress, comfort, lane_change) are weighted by the
    scenario's ``cost:`` section (:class:`~drive_il.config_cost.TaskCost`), the one cost every report
    measures; these three only steer the planner: they are not part of the task cost.
    """

    rear_headway: float = Field(
        default=2.0, ge=0, description="headway shortfall imposed on a faster follower (planner only)"
    )
    right_lane: float = Field(
        default=0.05, ge=0, description="distance from the rightmost lane (planner only)"
    )
    lane_end: float = Field(
        default=200.0, ge=0, description="being in a lane that ends before the others (planner only)"
    )


Margin = Annotated[float, Field(ge=0, le=20)]
"""A safety margin [m]: a negative one would shrink the boxes and hide contacts from the planner."""
Growth = Annotated[float, Field(ge=0, le=1)]
"""Margin growth per metre travelled: a negative one would shrink far predictions to nothing."""


class PlanningFrame(enum.StrEnum):
    """Where the expert predicts and scores (:mod:`drive_il.experts`)."""

    STRAIGHT = "straight"
    """One straight lane frame around the ego (:mod:`.frame`): exact on straight roads, and fast."""
    PATHS = "paths"
    """Every vehicle along its own lane chain, in world coordinates (:mod:`.path_planner`):
    curved roads, roundabouts and junctions."""


class RightOfWay(enum.StrEnum):
    """How the simulator resolves crossing and merging paths (``expert.frame: paths`` only)."""

    NONE = "none"
    """Nobody yields: each vehicle follows its leader on its own lanes (highway-env's plain ``Road``,
    e.g. the roundabout)."""
    PRIORITY = "priority"
    """highway-env's ``RegulatedRoad``: twice a second, of two vehicles whose constant-speed paths
    conflict within 3 s, the one on the lower-priority lane (the one behind on equal priority) stops;
    a policy-driven ego never does."""


class ExpertConfig(_Frozen):
    """The privileged planner expert: compute budget, shaping weights, safety margins, ego model.

    What it minimises (the task terms, the desired speed, the headway it keeps) is the scenario's
    ``cost:`` section (:mod:`drive_il.config_cost`), shared with every report.
    """

    frame: PlanningFrame = Field(
        default=PlanningFrame.STRAIGHT, description="straight | paths: the frame the expert plans in"
    )
    right_of_way: RightOfWay = Field(
        default=RightOfWay.NONE, description="none | priority: who yields where paths cross (paths frame)"
    )
    budget: PlannerBudget = Field(default_factory=PlannerBudget)
    weights: CostWeights = Field(default_factory=CostWeights)
    collision_margin_m: tuple[Margin, Margin] = Field(
        default=(1.0, 0.3), description="(longitudinal, lateral) margin added to boxes in the check [m]"
    )
    margin_growth: tuple[Growth, Growth] = Field(
        default=(0.04, 0.004),
        description="margin growth per metre the other vehicle is predicted to travel (longitudinal, lateral)",
    )
    lane_band_margin_m: float = Field(
        default=1.0,
        ge=0,
        le=3,
        description="how far beyond half a lane width a vehicle still counts as in it [m]",
    )
    speed_tau_s: float = Field(default=0.6, gt=0, le=5, description="ego speed response time constant [s]")
    lateral_tau_s: float = Field(default=0.8, gt=0, le=5, description="lateral response time constant [s]")
    decision_margin: float = Field(
        default=0.0,
        ge=0,
        le=10,
        description="keep IDLE unless another first action's best plan is cheaper by more than this",
    )
    instant_lane_changes: bool = Field(
        default=False,
        description="the other drivers change lanes in one step and see the ego on one lane only (SUMO "
        "without sublanes): while the ego straddles two lanes, a vehicle alongside in a lane next to them "
        "counts as a contact (:mod:`drive_il.experts.lane_jumps`; straight frame)",
    )
    route_change_m: float = Field(
        default=20.0,
        gt=0,
        le=500,
        description="road allowed for each lane change the ego's route still needs (an exit to reach) [m] "
        "(exit, validation seeds 200000-200019: 20 m took 20/20 exits, 30 m 19/20, 40 m 9/10 and slower)",
    )
