"""How a student's safety head turns into a decision: the veto, and an ensemble's members combined before it.

Pure functions on head outputs (``(B, 5)`` logits, then ``(B, 5)`` collision logits), which the C kernel
(:mod:`drive_il.learning.kernels`) and the ONNX graph (:mod:`drive_il.learning.onnx_graph`) compute the same;
:class:`~drive_il.learning.students.Student` drives through them.
"""

from __future__ import annotations

import enum
from collections.abc import Sequence

import numpy as np

from drive_il.config_student import EnsembleVeto
from drive_il.learning import kernels
from drive_il.sim.actions import MetaAction

N_META_ACTIONS = len(MetaAction)
META_ACTIONS = tuple(MetaAction)
"""By index: a tuple look-up where ``MetaAction(k)`` runs the enum's call machinery, 10 µs of a cold decision."""
LANE_CHANGES = (MetaAction.LANE_LEFT, MetaAction.LANE_RIGHT)
"""The meta-actions ``lane_change_threshold`` vetoes (``safety_threshold`` vetoes the others)."""


def per_action_thresholds(threshold: float, *, lane: float | None = None) -> tuple[float, ...]:
    """Each meta-action's veto threshold, in ``META_ACTIONS`` order: ``lane`` for the :data:`LANE_CHANGES`
    (``threshold`` when None), ``threshold`` for the rest."""
    lane = threshold if lane is None else lane
    return tuple(lane if a in LANE_CHANGES else threshold for a in META_ACTIONS)


class VetoFallback(enum.StrEnum):
    """What the safety veto does when it rates every meta-action above its threshold."""

    LEAST_RISKY = "least_risky"
    """Take the action the safety head rates least likely to collide."""
    POLICY = "policy"
    """Take the imitation head's best action, as without a veto: the head's ranking among actions it
    rates all unsafe is not what it was trained for."""


def veto(
    logits: np.ndarray,
    risk_logits: np.ndarray,
    *,
    threshold: float | Sequence[float],
    when_all_vetoed: VetoFallback = VetoFallback.LEAST_RISKY,
) -> np.ndarray:
    """Per row of ``(B, 5)`` logits and collision logits, the best action whose predicted collision
    probability is at most ``threshold`` (one for every action, or one per action); when every action is
    vetoed, the least risky (or, with ``VetoFallback.POLICY``, the best logit: the veto only restricts
    where it sees a safe way out). ``(B,)`` indices; the first of equal values wins.

    Imitation learns the expert's choice but not how bad each other choice is; a lane change
    into a car alongside is as likely a mistake as a late FASTER, and only one of them is fatal.
    The safety head learns, from the expert's own plans, which actions collide, and the student
    never takes one it rates above ``threshold``. The C kernel applies the same rule while driving, with
    the limit in float64 as here (numpy would compare float32 logits with a float32-rounded limit).
    """
    thresholds = np.broadcast_to(np.asarray(threshold, np.float64), (np.shape(risk_logits)[-1],))
    limits = np.array([kernels.risk_limit(float(t)) for t in thresholds])
    risk = np.asarray(risk_logits, np.float64)
    allowed = risk <= limits
    choice = np.where(allowed, logits, -np.inf).argmax(axis=1)
    vetoed_all = ~allowed.any(axis=1)
    fallback = risk if when_all_vetoed is VetoFallback.LEAST_RISKY else -np.asarray(logits, np.float64)
    choice[vetoed_all] = fallback[vetoed_all].argmin(axis=1)
    return choice


def combine_members(outputs: Sequence[np.ndarray], *, veto: EnsembleVeto = EnsembleVeto.MEAN) -> np.ndarray:
    """An ensemble's meta-action head from its members' ``(B, 5|10)`` outputs, float32 ``(B, 5|10)``.

    Logits: the log of the members' mean action probabilities (softmax). Collision logits: the logit of
    their mean collision probability, ``log(sum p) - log(sum (1 - p))``, with ``1 - p`` as the sigmoid of
    the negated logit so that a confident member keeps its precision. In float64, members in order, as
    the C kernel computes it. Why average: on the same data, students that differ only in their network
    seed crashed in 6 to 21 of 300 validation episodes; the mean of three crashed in 7 to 9.

    With ``EnsembleVeto.MAX`` the collision logits are the members' highest instead (any member vetoes).
    Why: the fe5 run's five-network student, on 600 validation episodes, crashed in 10 at 24.23 m/s with the
    mean at 0.05, in 16 at 24.68 with the mean at 0.1, and in 12 at 24.87 with the highest at 0.2 (README).
    """
    n = N_META_ACTIONS
    prob = np.zeros(np.shape(outputs[0]), np.float64)
    away = np.zeros((len(prob), prob.shape[1] - n), np.float64)
    for out in outputs:
        out = np.asarray(out, np.float64)
        logits = out[:, :n]
        top = logits.max(axis=1, keepdims=True)
        lse = top + np.log(np.exp(logits - top).sum(axis=1, keepdims=True))
        prob[:, :n] += np.exp(logits - lse)
        prob[:, n:] += 1.0 / (1.0 + np.exp(-out[:, n:]))
        away += 1.0 / (1.0 + np.exp(out[:, n:]))
    combined = np.empty_like(prob)
    combined[:, :n] = np.log(prob[:, :n]) - np.log(float(len(outputs)))
    combined[:, n:] = np.log(prob[:, n:]) - np.log(away)
    if veto is EnsembleVeto.MAX:
        combined[:, n:] = np.max([np.asarray(out, np.float64)[:, n:] for out in outputs], axis=0)
    return combined.astype(np.float32)
