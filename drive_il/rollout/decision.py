"""The Decision contract: what every policy hands the roll-out loop at every step.

A policy's :meth:`~drive_il.policies.base.Policy.decide` returns one :class:`Decision` per
decision step. It is the only way per-step facts leave a policy: the loop reads nothing
else from it (no attributes looked up after the fact), so a new policy cannot silently
miss a field the logs need, and a policy driven in another process or on another machine
tells the loop exactly what it would tell it here.

The fields, and who fills them:

- ``action``: what the ego does; None only when the simulator's own driver model acts
  (the autopilot, ``Observes.NOTHING``).
- ``driver`` and ``reason``: who produced ``action`` and why. A plain policy names itself
  (student, expert, reference, native); a mixture (DAgger's :class:`MixedDriver`) names
  whoever won this step, and the takeover reason (a :class:`TakeoverReason` value:
  ``predicted_collision``, ``low_ttc``, ``holding``, ``mixing``...) when the expert drove.
- ``label``: the expert's action for this state and the plan behind it, when the policy
  already asked the expert (the expert itself, a mixture that labels every state). When it
  is None and the step is recorded, the loop asks the recording's labeler instead.
- ``query``: whether and why the policy asked the expert for this state (:class:`Query`); a policy
  that labels only some states (query-efficient DAgger) says ``skipped`` for the others, and the
  loop then asks nobody: the step is recorded without a label, which keeps it out of every data set.
- ``cost_to_go``: the expert's estimated cost of every meta-action from this state, when
  the policy estimated it (AggreVaTe's roll-in driver, every ``query_every_steps``-th step).
- ``decision_ms``: wall time the policy took to decide [ms], measured by
  :meth:`Policy.decide` around :meth:`Policy.choose`; NaN when the simulator decided.

Counts a policy keeps over the episodes it drives (expert steps, agreements, takeovers,
simulator steps on clones) are not per-step facts; they come as one :class:`Tally` from
:meth:`Policy.tally` when a chunk of episodes is done.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING

import numpy as np

from drive_il.sim.actions import Action

if TYPE_CHECKING:  # the planner imports nothing from here; the annotation needs no import at run time
    from drive_il.experts.planner import Plan


class Driver(enum.StrEnum):
    """Who produced the executed action of a step (recorded in every log)."""

    STUDENT = "student"
    EXPERT = "expert"
    NATIVE = "native"
    """The simulator's own driver model (the autopilot)."""
    REFERENCE = "reference"
    """A search-based reference that uses the simulator itself (lookahead)."""


class Query(enum.StrEnum):
    """Whether and why the expert was asked to label a step (recorded with every step, ``Control.query``)."""

    DEFAULT = ""
    """The policy does not choose: the decision's own label, else the recording's labeler."""
    ALL = "all"
    """Asked, as at every state (DAgger labelling everything)."""
    UNCERTAIN = "uncertain"
    RISKY = "risky"
    BUDGET = "budget"
    """Asked because the query rule of that name picked the state (:mod:`drive_il.learning.queries`)."""
    DRIVES = "drives"
    """Asked because the expert drove the step (the gate's takeover, or beta-mixing): it must choose."""
    SKIPPED = "skipped"
    """Not asked: the step carries no label, and the loop must not label it either."""


@dataclass(frozen=True, eq=False)
class Label:
    """The expert's answer for one state: its action, and the plan it chose (None if it did not plan)."""

    action: Action
    plan: Plan | None = None


@dataclass(frozen=True, eq=False)
class CostToGo:
    """The expert's N-step cost-to-go of every meta-action from one state (AggreVaTe's label).

    Attributes:
        costs: ``(5,)`` Q_N(s, a), indexed by ``MetaAction`` value [cost units of :mod:`drive_il.learning.cost`].
        rollout_steps: simulator steps the estimate took on clones (its price).
    """

    costs: np.ndarray
    rollout_steps: int


@dataclass(frozen=True, eq=False)
class Decision:
    """One policy's decision at one step; see the module docstring for the contract."""

    action: Action | None
    driver: Driver
    reason: str = ""
    label: Label | None = None
    cost_to_go: CostToGo | None = None
    decision_ms: float = math.nan
    query: Query = Query.DEFAULT


@dataclass(frozen=True)
class Tally:
    """What a policy counted over the episodes it drove since it was built (one chunk of episodes).

    Attributes:
        steps: decisions taken.
        expert_steps: decisions the expert drove (takeovers and beta-mixing).
        agreements: decisions where the student's own proposal agreed with the expert's label.
        takeovers: times the takeover gate gave the wheel to the expert.
        rollout_steps: simulator steps spent on clones (AggreVaTe's cost-to-go roll-outs).
        queries: decisions where the expert was asked for a label (DAgger's mixture: every decision with
            ``dagger.query: all``, fewer with a query rule); ``agreements`` are counted over these.
        takeovers_predicted_collision, takeovers_low_ttc, takeovers_disagreement_in_risk: the takeovers
            by what triggered them (the gate's reason at the step it took the wheel); they sum to ``takeovers``.
    """

    steps: int = 0
    expert_steps: int = 0
    agreements: int = 0
    takeovers: int = 0
    rollout_steps: int = 0
    takeovers_predicted_collision: int = 0
    takeovers_low_ttc: int = 0
    takeovers_disagreement_in_risk: int = 0
    queries: int = 0

    def __add__(self, other: Tally) -> Tally:
        """Counts of both chunks: every count is a sum over episodes, so chunks add up."""
        return Tally(**{f.name: getattr(self, f.name) + getattr(other, f.name) for f in fields(Tally)})
