"""The scenario's ``cost:`` section: the one task cost the expert minimises and every report measures.

A decision's cost is a weighted sum of terms, each normalised to [0, 1], read from world facts
every backend gives (the ego's speed, the bumper gap to the vehicle ahead in its lane, its
offset from the lane centre, lane changes), then divided by the collision weight so that a
step costs at most 1:

    c_t = (progress * p_t + headway * h_t + comfort * a_t + lane_change * l_t + lane_offset * o_t) / collision

- p_t progress: the speed shortfall ``max(v* - v, 0) / v*`` from the desired speed v*;
- h_t headway: ``clip((g* - g) / g*, 0, 1)**2``, the gap g to the vehicle ahead in the ego's
  lane against ``g* = min_gap_m + v * time_headway_s``;
- a_t comfort: ``min(a**2 / (3 m/s^2)**2, 1)``, a the ego's mean acceleration over the decision;
- l_t lane_change: 1 when the ego crossed into a neighbouring lane of its segment;
- o_t lane_offset: ``min((offset / lane width)**2, 1)``, the lane-keeping scenario's notion of
  progress (highway-env's lane-keeping reward is ``1 - o_t``);
- a collision is absorbing: its step and every step left to the horizon cost 1, the most a
  step can (the validator keeps the other weights' sum below the collision weight).

The planner (:mod:`drive_il.experts.costs`) scores its predicted futures with these same
weights and normalisations (collision, headway, speed = progress, comfort, lane_change), plus
shaping terms only it has (``expert.weights``: rear_headway, right_lane, lane_end); the
planner's collision term is its horizon's version of absorbing (``1 + fraction of the
horizon left``). :mod:`drive_il.learning.cost` computes c_t from recorded steps; AggreVaTe's
roll-outs, the horizon experiment, Scheffé selection, the budget experiment and the gymnasium
env's reward all call it. The lane-keeping scenario's expert is pure pursuit, not a cost
minimiser: its cost section weighs lane_offset only, and pure pursuit drives it down.
"""

from __future__ import annotations

from pydantic import Field, model_validator

from drive_il.config_seeds import _Frozen

COMFORT_SCALE_MPS2 = 3.0
"""Acceleration that makes the comfort term 1 [m/s^2] (the planner's ``accel**2 / 9``)."""


class TaskCost(_Frozen):
    """Weights and reference values of the task cost (module docstring); defaults are the planner's."""

    collision: float = Field(default=1000.0, gt=0, description="a step in or after a collision")
    progress: float = Field(default=5.0, ge=0, description="speed shortfall from desired_speed_mps")
    headway: float = Field(default=4.0, ge=0, description="time-headway shortfall to the vehicle ahead")
    comfort: float = Field(default=0.05, ge=0, description="squared acceleration / (3 m/s^2)^2")
    lane_change: float = Field(default=0.05, ge=0, description="per lane change")
    lane_offset: float = Field(default=0.0, ge=0, description="(offset from the lane centre / lane width)^2")
    desired_speed_mps: float | None = Field(
        default=None, gt=0, le=60, description="v* of the progress term; None: the top target speed"
    )
    time_headway_s: float = Field(default=1.0, ge=0, le=5, description="headway the cost asks for [s]")
    min_gap_m: float = Field(default=3.0, ge=0, le=50, description="bumper gap it asks for at standstill [m]")

    @model_validator(mode="after")
    def _collision_is_the_worst_step(self) -> TaskCost:
        others = self.progress + self.headway + self.comfort + self.lane_change + self.lane_offset
        if others > self.collision:
            raise ValueError(
                f"collision ({self.collision}) must be at least the other weights' sum ({others}): "
                "a collision step is the most a step can cost"
            )
        return self
