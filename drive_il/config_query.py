"""The ``dagger.query`` settings: which visited states DAgger asks the expert to label.

Kept apart from :mod:`drive_il.config` (its ``DAggerConfig`` inherits these fields) so that the
query rule's settings and their cross-field checks live together. The rules themselves are
:mod:`drive_il.learning.queries`.
"""

from __future__ import annotations

import enum
import math

from pydantic import Field, model_validator

from drive_il.config_seeds import _Frozen

MAX_ENTROPY_NATS = math.log(5)
"""Entropy of the uniform distribution over the five meta-actions [nats]: the most uncertain a student can be."""


class QueryMode(enum.StrEnum):
    """Which states of a DAgger round the expert labels (and so is run at)."""

    ALL = "all"
    """Every visited state (DAgger as published; the default)."""
    UNCERTAIN = "uncertain"
    """States where the student's action distribution has entropy >= ``query_entropy_nats`` (novelty)."""
    RISKY = "risky"
    """States where the safety head gives the student's action a collision probability >= ``query_risk``,
    or the time-to-collision is under ``handback_ttc_s`` (near a takeover): ThriftyDAgger's risk."""
    BUDGET = "budget"
    """At most ``query_budget`` labels a round, spent on the most uncertain states (entropy above the
    quantile that the budget's share of the states implies)."""


class QueryFields(_Frozen):
    """The query settings of the ``dagger:`` section; the expert drives (and labels) whenever the gate fires."""

    query: QueryMode = QueryMode.ALL
    query_entropy_nats: float = Field(
        default=0.5,
        gt=0,
        lt=MAX_ENTROPY_NATS,
        description="uncertain: ask where the student's action entropy is at least this [nats, < ln 5]",
    )
    query_risk: float = Field(
        default=0.02,
        gt=0,
        lt=1,
        description="risky: ask where the safety head's collision probability of the student's action is at least this",
    )
    query_budget: int | None = Field(
        default=None,
        ge=1,
        le=10_000_000,
        description="budget: expert labels per round (split evenly over its episodes); required by query: budget",
    )

    @model_validator(mode="after")
    def _query_settings(self) -> QueryFields:
        """A budget exactly when the mode spends one (the checks against the rest of ``dagger:`` are its own)."""
        if self.query is QueryMode.BUDGET and self.query_budget is None:
            raise ValueError("query: budget needs query_budget (expert labels per round)")
        if self.query is not QueryMode.BUDGET and self.query_budget is not None:
            raise ValueError(f"query_budget: applies only to query: budget (query is {self.query.value})")
        return self
