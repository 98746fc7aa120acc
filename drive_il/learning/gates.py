"""Expert takeover: when the expert takes the wheel from the student, and when it hands it back.

A small state machine over two per-step judgements made by the caller:

- ``unsafe``: the situation calls for the expert now (safety gate: the expert's planner
  predicts a collision for the student's action, or the time-to-collision is under
  ``takeover_ttc_s``; discrepancy gate, SafeDAgger-style: the student disagrees with the
  expert in a risky state);
- ``safe``: the situation is calm enough to hand back (TTC above ``handback_ttc_s`` and the
  student's action judged harmless).

Hysteresis (``handback`` stricter than ``takeover``), a minimum takeover duration and a
number of consecutive safe steps before handing back keep the expert from flickering in
and out, which LazyDAgger shows matters for both label quality and context switches.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

from drive_il.config import DAggerConfig, Gate


class TakeoverReason(enum.StrEnum):
    NONE = ""
    PREDICTED_COLLISION = "predicted_collision"
    LOW_TTC = "low_ttc"
    DISAGREEMENT_IN_RISK = "disagreement_in_risk"
    HOLDING = "holding"
    """Still driving: the minimum takeover or the safe-steps count has not elapsed."""
    MIXING = "mixing"
    """Not a takeover: DAgger's beta-mixing gave this step to the expert."""


@dataclass(frozen=True)
class Judgement:
    """What the caller measured this step."""

    student_collides: bool
    ttc_s: float
    disagrees: bool


@dataclass
class TakeoverGate:
    """Decides, step by step, whether the expert drives. Reset at every episode."""

    gate: Gate
    takeover_ttc_s: float
    handback_ttc_s: float
    min_takeover_steps: int
    safe_steps_to_handback: int
    active: bool = False
    steps_active: int = 0
    safe_streak: int = 0
    takeovers: int = 0

    @classmethod
    def from_config(cls, config: DAggerConfig) -> TakeoverGate:
        return cls(
            gate=config.gate,
            takeover_ttc_s=config.takeover_ttc_s,
            handback_ttc_s=config.handback_ttc_s,
            min_takeover_steps=config.min_takeover_steps,
            safe_steps_to_handback=config.safe_steps_to_handback,
        )

    def reset(self) -> None:
        self.active, self.steps_active, self.safe_streak, self.takeovers = False, 0, 0, 0

    def unsafe(self, j: Judgement) -> TakeoverReason:
        if self.gate is Gate.SAFETY:
            if j.student_collides:
                return TakeoverReason.PREDICTED_COLLISION
            if j.ttc_s < self.takeover_ttc_s:
                return TakeoverReason.LOW_TTC
        elif (
            self.gate is Gate.DISCREPANCY
            and j.disagrees
            and (j.student_collides or j.ttc_s < self.handback_ttc_s)
        ):
            return TakeoverReason.DISAGREEMENT_IN_RISK
        return TakeoverReason.NONE

    def safe(self, j: Judgement) -> bool:
        return j.ttc_s >= self.handback_ttc_s and not j.student_collides

    def step(self, j: Judgement) -> TakeoverReason:
        """Whether the expert drives this step (a non-empty reason) or the student does (NONE)."""
        if self.gate is Gate.NONE:
            return TakeoverReason.NONE
        if not self.active:
            reason = self.unsafe(j)
            if reason:
                self.active, self.steps_active, self.safe_streak = True, 1, 0
                self.takeovers += 1
            return reason
        self.steps_active += 1
        self.safe_streak = self.safe_streak + 1 if self.safe(j) else 0
        if self.steps_active > self.min_takeover_steps and self.safe_streak >= self.safe_steps_to_handback:
            self.active, self.steps_active, self.safe_streak = False, 0, 0
            return TakeoverReason.NONE
        return self.unsafe(j) or TakeoverReason.HOLDING
