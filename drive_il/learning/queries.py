"""Query-efficient DAgger: which visited states the expert is asked to label (``dagger.query``).

DAgger as published asks the expert at every state the student visits; the expert is the
expensive part (about 20 ms a label against the student's 0.015 ms), and in late rounds the
student already agrees with it on most of its own states. These rules spend the expert where
the student is likely wrong or where a mistake is costly, after the interactive-imitation
literature (field notes):

- ``uncertain``: the student's action distribution has high entropy (ThriftyDAgger's novelty,
  with the categorical head's entropy in place of an ensemble's variance);
- ``risky``: the safety head rates the student's own action likely to collide, or the
  time-to-collision is under the hand-back threshold, where the gate is near a takeover
  (ThriftyDAgger's risk, SafeDAgger's predicted discrepancy in risk);
- ``budget``: at most a fixed number of labels a round, spent on the most uncertain states: the
  entropy threshold is the quantile of the student's entropies on the states it is about to see
  (estimated on the previous round's) that leaves the budget's share above it, and each episode
  stops asking once its share is spent (episodes are independent, so workers need not talk).

Whatever the rule, the expert drives, and so labels, whenever the gate or beta-mixing gives it
the wheel. Every expert call is a label: a state the expert was run at is never thrown away.
All functions here are pure, on arrays; :class:`QueryRule` is the per-step form the roll-out
driver uses.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drive_il.config import QueryMode, Scenario
from drive_il.learning.students import StudentFiles
from drive_il.recording.dataset import load_dataset
from drive_il.rollout.decision import Query


def entropy_nats(logits: np.ndarray) -> np.ndarray:
    """Entropy [nats] of the softmax of ``logits`` ``(B, A)`` -> ``(B,)``; 0 (certain) to ln A (uniform)."""
    z = np.asarray(logits, np.float64)
    z = z - z.max(axis=-1, keepdims=True)
    p = np.exp(z)
    p /= p.sum(axis=-1, keepdims=True)
    return -(p * np.where(p > 0, np.log(np.where(p > 0, p, 1.0)), 0.0)).sum(axis=-1)


def collision_probability(risk_logits: np.ndarray, actions: np.ndarray) -> np.ndarray:
    """The safety head's probability that each row's chosen action collides: ``(B, A)``, ``(B,)`` -> ``(B,)``."""
    chosen = np.take_along_axis(np.asarray(risk_logits, np.float64), np.asarray(actions)[:, None], axis=1)
    return 1.0 / (1.0 + np.exp(-chosen[:, 0]))


def budget_threshold(entropies: np.ndarray, share: float) -> float:
    """The entropy [nats] above which ``share`` (0..1] of ``entropies`` lies: a budget's threshold.

    ``share`` is the budget's fraction of the states a round will visit; an empty sample asks everywhere
    (threshold 0), a share of 1 or more too.
    """
    if len(entropies) == 0 or share >= 1.0:
        return 0.0
    return float(np.quantile(np.asarray(entropies, np.float64), 1.0 - share))


@dataclass(frozen=True)
class QueryRule:
    """One query rule with its thresholds, for one round.

    Attributes:
        mode: which rule (never ``all``: that one needs no rule).
        entropy_nats: ``uncertain`` and ``budget``: ask at entropy >= this [nats].
        risk: ``risky``: ask at a collision probability of the student's action >= this.
        near_ttc_s: ``risky``: ask below this time-to-collision [s] (the gate's hand-back threshold).
        quota: ``budget``: labels per episode at most (the gate's own count towards it); None: no cap.
    """

    mode: QueryMode
    entropy_nats: float = math.inf
    risk: float = 1.0
    near_ttc_s: float = 0.0
    quota: int | None = None

    def asks(self, *, entropy: float, risk: float, ttc_s: float, asked: int) -> Query:
        """Whether to ask the expert at a state: the rule's name, or ``SKIPPED``.

        ``entropy`` [nats] and ``risk`` (probability) are the student's at this state, ``ttc_s`` [s] the
        time-to-collision, ``asked`` the labels this episode so far.
        """
        if self.mode is QueryMode.RISKY:
            return Query.RISKY if risk >= self.risk or ttc_s < self.near_ttc_s else Query.SKIPPED
        if self.quota is not None and asked >= self.quota:
            return Query.SKIPPED
        if entropy >= self.entropy_nats:
            return Query.BUDGET if self.mode is QueryMode.BUDGET else Query.UNCERTAIN
        return Query.SKIPPED


def queried_mask(
    rule: QueryRule, entropies: np.ndarray, risks: np.ndarray, ttcs_s: np.ndarray, *, forced: np.ndarray
) -> np.ndarray:
    """Which steps of one episode ``(T,)`` the expert labels: the rule's picks, online, plus ``forced``
    (the steps the expert drove, which it labels whatever the rule says and which count towards a quota).

    The batch form of the driver's per-step loop, for tests and analysis.
    """
    asked, out = 0, np.zeros(len(entropies), bool)
    for t in range(len(entropies)):
        pick = rule.asks(
            entropy=float(entropies[t]), risk=float(risks[t]), ttc_s=float(ttcs_s[t]), asked=asked
        )
        out[t] = bool(forced[t]) or pick is not Query.SKIPPED
        asked += int(out[t])
    return out


def rule_for(
    mode: QueryMode,
    *,
    entropy_nats: float,
    risk: float,
    near_ttc_s: float,
    budget: int | None = None,
    episodes: int = 1,
    calibration_entropies: np.ndarray | None = None,
    steps_per_episode: int = 1,
) -> QueryRule | None:
    """The rule of ``mode`` for one round; None for ``all``.

    ``budget``: labels for the round, ``episodes`` it drives of ``steps_per_episode`` decisions each;
    its threshold is :func:`budget_threshold` of ``calibration_entropies`` (the student's entropies on
    states like those it will visit) at the per-episode quota's share of the steps.
    """
    if mode is QueryMode.ALL:
        return None
    if mode is QueryMode.BUDGET:
        if budget is None:
            raise ValueError("query: budget needs a budget")
        quota = max(1, budget // max(1, episodes))
        sample = calibration_entropies if calibration_entropies is not None else np.zeros(0)
        threshold = budget_threshold(sample, quota / max(1, steps_per_episode))
        return QueryRule(mode=mode, entropy_nats=threshold, quota=quota)
    return QueryRule(mode=mode, entropy_nats=entropy_nats, risk=risk, near_ttc_s=near_ttc_s)


def round_rule(
    scenario: Scenario, student: StudentFiles, calibration_logs: Sequence[Path]
) -> QueryRule | None:
    """The rule ``scenario.dagger.query`` sets for a round driven by ``student``; None for ``all``.

    ``budget`` calibrates its threshold on the states of ``calibration_logs`` (the previous round's, or
    the demonstrations before round 1), labelled or not: the student's entropies there stand in for
    those on the states it is about to visit.
    """
    cfg = scenario.dagger
    entropies = None
    if cfg.query is QueryMode.BUDGET:
        states = load_dataset(calibration_logs, world_hash=scenario.world_hash(), labelled_only=False)
        logits = student.load(scenario=scenario).forward(states.observations, states.history)
        entropies = entropy_nats(logits)
    return rule_for(
        cfg.query,
        entropy_nats=cfg.query_entropy_nats,
        risk=cfg.query_risk,
        near_ttc_s=cfg.handback_ttc_s,
        budget=cfg.query_budget,
        episodes=cfg.episodes_per_round,
        calibration_entropies=entropies,
        steps_per_episode=scenario.timing.decisions_per_episode,
    )
