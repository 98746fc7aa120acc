"""One point of the label-budget experiment, shared by the experiment that makes it and the report that reads it."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class BudgetPoint:
    """One (learner, budget) over its K runs: means, and 95% two-level bootstrap intervals."""

    learner: str
    budget: int
    runs: int
    episodes: int
    labels: float
    expert_s: float
    collision_rate: float
    collision_rate_ci95: tuple[float, float]
    cost: float
    cost_ci95: tuple[float, float]
