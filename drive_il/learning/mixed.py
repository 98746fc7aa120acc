"""DAgger's roll-out driver: the student at the wheel, the expert beside it labelling, mixing in, taking over.

One :class:`MixedDriver` per worker drives a round's episodes (:func:`make_mixed` builds it from a
saved student). Without a query rule the expert labels every visited state, as DAgger does; with one
(``dagger.query``, :mod:`drive_il.learning.queries`) only the states the rule picks and those the
expert drove, and the others are recorded unlabelled (``Query.SKIPPED``), so the aggregate skips them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from drive_il.config import ActionConfig, QueryMode, Scenario
from drive_il.experts.factory import make_expert
from drive_il.learning.gates import Judgement, TakeoverGate, TakeoverReason
from drive_il.learning.queries import QueryRule, collision_probability, entropy_nats
from drive_il.learning.students import N_META_ACTIONS, Student, StudentFiles, action_to_unit
from drive_il.policies.base import Observes, Policy
from drive_il.rollout.decision import Decision, Driver, Label, Query, Tally
from drive_il.sim.actions import Action, MetaAction
from drive_il.sim.safety import time_to_collision_s
from drive_il.sim.world import World

AGREEMENT_TOLERANCE = 0.2
"""Continuous actions agree when both unit-scaled controls are this close (as in BC's agreement)."""
MIXING_STREAM = 2
"""Index of the beta-mixing RNG stream in an episode seed's SeedSequence."""


def actions_agree(
    a: Action, b: Action, config: ActionConfig, *, tolerance: float = AGREEMENT_TOLERANCE
) -> bool:
    """Same meta-action, or continuous controls within ``tolerance`` of each other in [-1, 1] units."""
    if isinstance(a, MetaAction) or isinstance(b, MetaAction):
        return a == b
    return bool((np.abs(action_to_unit(a, config) - action_to_unit(b, config)) <= tolerance).all())


@dataclass(kw_only=True)
class MixedDriver(Policy):
    """The student at the wheel, the expert beside it: labels the states ``rule`` picks (all without one),
    mixes in, takes over."""

    student: Student
    expert: Policy
    gate: TakeoverGate
    beta: float
    rule: QueryRule | None = None
    """None: the expert labels every state (``dagger.query: all``); else only where the rule asks."""
    name: str = "dagger"
    observes = Observes.SENSOR_AND_WORLD
    _rng: np.random.Generator = field(default_factory=lambda: np.random.default_rng(0), init=False)
    _steps: int = field(default=0, init=False)
    _expert_steps: int = field(default=0, init=False)
    _agreements: int = field(default=0, init=False)
    _queries: int = field(default=0, init=False)
    _asked_this_episode: int = field(default=0, init=False)
    _takeovers: int = field(default=0, init=False)
    _triggers: dict[TakeoverReason, int] = field(default_factory=dict, init=False)

    def reset(self, *, seed: int) -> None:
        self.student.reset(seed=seed)
        self.expert.reset(seed=seed)
        self.gate.reset()
        self._rng = np.random.default_rng(np.random.SeedSequence([int(seed), MIXING_STREAM]))
        self._asked_this_episode = 0

    def choose(self, observation: tuple[np.ndarray, World]) -> Decision:
        """Whoever drives, the decision carries the expert's label where it was asked (every state without a rule).

        The gate's expert-based judgements (the planner's predicted collision of the student's action, the
        disagreement) exist only where the expert was asked; elsewhere it judges by the time-to-collision
        alone, which the privileged world gives for free. When it (or mixing) hands the expert the wheel,
        the expert is asked then: that call is a label too (``Query.DRIVES``).
        """
        vector, world = observation
        ttc_s = time_to_collision_s(world)
        proposal, query = self._propose(vector, ttc_s)
        if query is Query.SKIPPED and self.gate.active:  # the expert holds the wheel: it will likely drive
            query = Query.DRIVES
        label = self.expert.choose(world).label if query is not Query.SKIPPED else None
        takeovers_before = self.gate.takeovers
        reason = self.gate.step(_judgement(proposal, label, ttc_s, self.student.action))
        if self.gate.takeovers > takeovers_before:  # the gate took the wheel this step, for ``reason``
            self._takeovers += 1
            self._triggers[reason] = self._triggers.get(reason, 0) + 1
        if not reason and self._rng.random() < self.beta:
            reason = TakeoverReason.MIXING
        if reason and label is None:
            label, query = self.expert.choose(world).label, Query.DRIVES
        self._steps += 1
        if label is not None:
            self._queries += 1
            self._asked_this_episode += 1
            self._agreements += actions_agree(proposal, label.action, self.student.action)
        if reason:
            self._expert_steps += 1
            return Decision(
                action=label.action, driver=Driver.EXPERT, reason=reason.value, label=label, query=query
            )
        return Decision(action=proposal, driver=Driver.STUDENT, label=label, query=query)

    def _propose(self, vector: np.ndarray, ttc_s: float) -> tuple[Action, Query]:
        """The student's action, and whether the rule asks the expert here (``DEFAULT``: no rule, always)."""
        if self.rule is None:
            return self.student.act(vector), Query.DEFAULT
        action, out = self.student.proposal(vector)
        entropy = risk = 0.0  # each rule reads one of them: compute only that one, every visited state
        if self.rule.mode is QueryMode.RISKY:  # the config ensures a safety head
            risk = float(collision_probability(out[None, N_META_ACTIONS:], np.array([int(action)]))[0])
        else:
            entropy = float(entropy_nats(out[None, :N_META_ACTIONS])[0])
        return action, self.rule.asks(entropy=entropy, risk=risk, ttc_s=ttc_s, asked=self._asked_this_episode)

    def tally(self) -> Tally:
        return Tally(
            steps=self._steps,
            queries=self._queries,
            expert_steps=self._expert_steps,
            agreements=self._agreements,
            takeovers=self._takeovers,
            takeovers_predicted_collision=self._triggers.get(TakeoverReason.PREDICTED_COLLISION, 0),
            takeovers_low_ttc=self._triggers.get(TakeoverReason.LOW_TTC, 0),
            takeovers_disagreement_in_risk=self._triggers.get(TakeoverReason.DISAGREEMENT_IN_RISK, 0),
        )


def _judgement(proposal: Action, label: Label | None, ttc_s: float, config: ActionConfig) -> Judgement:
    """What the gate sees: the expert planner's verdict on the student's action where it was asked, TTC always."""
    if label is None:
        return Judgement(student_collides=False, ttc_s=ttc_s, disagrees=False)
    plan = label.plan
    collides = (
        plan.judges(proposal)[1] if isinstance(proposal, MetaAction) and plan.action_collides else False
    )
    return Judgement(
        student_collides=collides, ttc_s=ttc_s, disagrees=not actions_agree(proposal, label.action, config)
    )


def make_mixed(
    student: StudentFiles, beta: float, scenario: Scenario, *, rule: QueryRule | None = None
) -> MixedDriver:
    """Picklable factory body: the mixture of a saved student and a fresh expert, for one worker."""
    return MixedDriver(
        student=student.load(scenario=scenario),
        expert=make_expert(scenario),
        gate=TakeoverGate.from_config(scenario.dagger),
        beta=beta,
        rule=rule,
    )
