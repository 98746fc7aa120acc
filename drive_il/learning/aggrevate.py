"""AggreVaTe: DAgger whose labels are the expert's cost-to-go for every action, not its action.

Ross and Bagnell's AggreVaTe uses the loss l_t(a) = A*(s_t, a) at states s_t ~ d^{pi_t}
(the lecture, section 2). Here, at every ``query_every_steps``-th state the student visits:

1. for each of the 5 meta-actions a, clone the simulator (:meth:`Backend.clone`), take a,
   then let the expert drive, ``rollout_steps`` decisions in all, and sum the task cost of
   :mod:`.cost` (the scenario's ``cost:`` section, the cost the expert's planner minimises: in
   [0, 1) per step, a collision costing 1 for every step left): Q_N(s, a), the expert's N-step
   cost-to-go. N must reach past a bad action's collision (``AggreVaTeConfig.rollout_steps``);
2. A*(s, a) = Q_N(s, a) - Q_N(s, pi*(s)), the advantage over the expert's own action (negative
   where the roll-out found something better than the expert);
3. the five costs go to the log with the step (topic ``/drive_il/cost_to_go`` and the episode's
   samples), the student is retrained on all rounds from the logs with a cost-sensitive loss:

   - ``soft-argmin`` (default): cross-entropy to softmax(-A*/temperature), a cost-sensitive
     classification target that prefers cheap actions and keeps near-ties soft;
   - ``expected-advantage``: sum_a pi(a|s) A*(s, a), the lecture's loss in expectation under the
     student's softmax (linear in pi, as in a policy-gradient step with A* for A^{pi}).

States without roll-outs (the demonstrations, unqueried steps) get A*(s, a) = N * 1{a != pi*(s)}:
the 0/1 loss times the largest advantage an N-step roll-out can show, DAgger's bound
A* <= sup|A*| 1{a != pi*(s)}. The price of all this is counted in simulator steps on clones
(``rollout_steps`` in ``rounds.json``) and in expert decisions inside them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from functools import partial

import numpy as np
import torch

from drive_il.config import AggreVaTeConfig, AggreVaTeLoss, Scenario
from drive_il.errors import PolicyError
from drive_il.experts.factory import make_expert
from drive_il.learning.bc import Objective
from drive_il.learning.cost import horizon_cost, step_costs
from drive_il.learning.dagger import Learner, MixedDriver, make_mixed
from drive_il.learning.students import StudentFiles
from drive_il.policies.base import Observes, Policy
from drive_il.recording.dataset import Dataset
from drive_il.rollout.decision import CostToGo, Decision, Tally
from drive_il.rollout.episode import EgoTrace
from drive_il.sim.actions import Action, ActionSpace, MetaAction
from drive_il.sim.backend import Backend, EventKind

ACTIONS = tuple(MetaAction)


def rollout_cost(
    twin: Backend, first: Action, expert: Policy, scenario: Scenario, *, steps: int
) -> tuple[float, int]:
    """(task cost, simulator steps) of ``first`` and then the expert on ``twin``, ``steps`` decisions in all.

    ``twin`` is consumed: pass a clone. Priced by :mod:`.cost` from the roll-out's ego facts, as a
    recorded episode is: a collision makes its decision and every remaining one cost 1.
    """
    trace = EgoTrace.start()
    trace.add(twin.world())
    used, action, collided = 0, first, False
    for _ in range(steps):
        result = twin.step(action)
        used += 1
        trace.add(result.world)
        collided = any(e.kind is EventKind.COLLISION for e in result.events)
        if collided or result.done:
            break
        action = expert.act(result.world)
    return horizon_cost(step_costs(trace, scenario), collided=collided, horizon_steps=steps), used


def cost_to_go(
    backend: Backend, expert: Policy, scenario: Scenario, *, steps: int, actions: Sequence[Action] = ACTIONS
) -> tuple[np.ndarray, int]:
    """Q_N(s, a) for each of ``actions`` (default: every meta-action, by value) at ``backend``'s state,
    which is left untouched, priced with ``scenario``'s task cost; and the simulator steps it took."""
    costs, used = np.zeros(len(actions)), 0
    for k, a in enumerate(actions):
        costs[k], n = rollout_cost(backend.clone(), a, expert, scenario, steps=steps)
        used += n
    return costs, used


def advantages(costs: np.ndarray, labels: np.ndarray, *, fallback: float) -> np.ndarray:
    """A*(s, a) = Q(s, a) - Q(s, pi*(s)) per row; rows without costs (NaN) get ``fallback`` * 1{a != label}."""
    costs = np.asarray(costs, np.float64)
    labels = np.asarray(labels, np.int64)
    rows = np.arange(len(labels))
    estimated = np.isfinite(costs).all(axis=1)
    adv = np.where(np.arange(costs.shape[1])[None, :] == labels[:, None], 0.0, fallback)
    adv[estimated] = costs[estimated] - costs[rows[estimated], labels[estimated]][:, None]
    return adv


def soft_targets(adv: np.ndarray, *, temperature: float) -> np.ndarray:
    """softmax(-A*/temperature) per row: the target distribution of the soft-argmin loss."""
    z = -np.asarray(adv, np.float64) / temperature
    z -= z.max(axis=1, keepdims=True)
    p = np.exp(z)
    return p / p.sum(axis=1, keepdims=True)


def soft_argmin_loss(logits: torch.Tensor, targets: torch.Tensor, weights: torch.Tensor) -> torch.Tensor:
    """Weighted mean cross-entropy of ``logits`` to the soft targets ``(B, A)``."""
    nll = -(targets * torch.log_softmax(logits, dim=1)).sum(dim=1)
    return (nll * weights).sum() / weights.sum().clamp_min(1e-8)


def expected_advantage_loss(
    logits: torch.Tensor, neg_advantages: torch.Tensor, weights: torch.Tensor
) -> torch.Tensor:
    """Weighted mean of sum_a pi(a|s) A*(s, a); targets are -A* so that their argmax is the best action."""
    expected = -(torch.softmax(logits, dim=1) * neg_advantages).sum(dim=1)
    return (expected * weights).sum() / weights.sum().clamp_min(1e-8)


def objective_for(config: AggreVaTeConfig) -> Objective:
    """The cost-sensitive training objective of ``config`` on a data set's logged cost-to-go."""
    fallback = float(config.rollout_steps)
    if config.loss is AggreVaTeLoss.SOFT_ARGMIN:
        return Objective(
            name=f"aggrevate/{config.loss.value}",
            targets=lambda d: soft_targets(
                advantages(d.cost_to_go, d.label_meta, fallback=fallback), temperature=config.temperature
            ).astype(np.float32),
            loss=soft_argmin_loss,
        )
    return Objective(
        name=f"aggrevate/{config.loss.value}",
        targets=lambda d: (-advantages(d.cost_to_go, d.label_meta, fallback=fallback)).astype(np.float32),
        loss=expected_advantage_loss,
    )


@dataclass(kw_only=True)
class AggreVaTeDriver(MixedDriver):
    """DAgger's roll-in driver (student, beta-mixing, takeover gate) that also estimates Q_N at its states."""

    scenario: Scenario
    """Whose task cost the roll-outs measure."""
    rollout_expert: Policy | None = None
    rollout_steps_per: int = 8
    query_every_steps: int = 2
    name: str = "aggrevate"
    _rollout_steps: int = field(default=0, init=False)
    _step: int = field(default=0, init=False)

    observes = Observes.SENSOR_AND_SIMULATOR

    def reset(self, *, seed: int) -> None:
        super().reset(seed=seed)
        self._step = 0

    def choose(self, observation: tuple[np.ndarray, Backend]) -> Decision:
        """The mixture's decision, with the cost-to-go of every meta-action at every queried step."""
        vector, backend = observation
        decision = super().choose((vector, backend.world()))
        queried = self._step % self.query_every_steps == 0
        self._step += 1
        if not queried:
            return decision
        expert = self.rollout_expert or self.expert
        costs, used = cost_to_go(backend, expert, self.scenario, steps=self.rollout_steps_per)
        self._rollout_steps += used
        return replace(decision, cost_to_go=CostToGo(costs=costs, rollout_steps=used))

    def tally(self) -> Tally:
        return replace(super().tally(), rollout_steps=self._rollout_steps)


def make_aggrevate(student: StudentFiles, beta: float, scenario: Scenario) -> AggreVaTeDriver:
    """Picklable factory body: the roll-in mixture plus a second expert that drives the roll-outs."""
    mixed = make_mixed(student, beta, scenario)
    return AggreVaTeDriver(
        student=mixed.student,
        expert=mixed.expert,
        gate=mixed.gate,
        beta=beta,
        scenario=scenario,
        rollout_expert=make_expert(scenario),
        rollout_steps_per=scenario.aggrevate.rollout_steps,
        query_every_steps=scenario.aggrevate.query_every_steps,
    )


def _driver(student: StudentFiles, beta: float):
    return partial(make_aggrevate, student, beta)


def aggrevate_learner(scenario: Scenario) -> Learner:
    """The :class:`Learner` that turns :func:`run_dagger` into AggreVaTe (meta-actions only)."""
    if scenario.action.space is not ActionSpace.DISCRETE_META:
        raise PolicyError(
            f"--learner aggrevate: needs {ActionSpace.DISCRETE_META.value} actions to enumerate; "
            f"scenario {scenario.name} uses {scenario.action.space.value}"
        )
    return Learner(name="aggrevate", driver=_driver, objective=objective_for(scenario.aggrevate))


def expert_cost(data: Dataset, rollout_steps: int) -> dict[str, int]:
    """Labels and roll-out steps: what an AggreVaTe or DAgger run asked of the expert and the simulator."""
    return {
        "labels": len(data),
        "cost_to_go_states": int(np.isfinite(data.cost_to_go).all(axis=1).sum()),
        "rollout_steps": int(rollout_steps),
    }
