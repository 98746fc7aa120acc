"""Paired tests between the label-budget experiment's learners at each budget.

Every student drives the same N evaluation seeds, and at one budget the learners' K training
runs share their training slices (run r of every learner trains on slice r), so learner A's
episode (run r, seed s) and learner B's met the same traffic after the same training seeds: a
pair. At each budget: DAgger against BC, then every other learner present against DAgger (the
reference interactive learner), each with the exact McNemar test on collisions and a paired
bootstrap of the task cost (:mod:`drive_il.evaluation.paired`), over the K x N pairs both drove.
The K x N pairs are not independent draws of traffic (each seed is in K pairs), so p is that of
the pooled pairs; the two-level intervals of the points stay the measure of seed-to-seed spread.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Protocol

import numpy as np

from drive_il.evaluation.paired import Comparison, compare_collisions, compare_means

REFERENCE = "dagger"
BASELINE = "bc"


class PairedRun(Protocol):
    """What a paired test reads of a :class:`~drive_il.experiments.budget.BudgetRun`."""

    learner: str
    budget: int
    train_seed: int
    collided: tuple[bool, ...]
    cost: tuple[float, ...]
    seeds: tuple[int, ...]


def pairs_at(learners: Sequence[str]) -> list[tuple[str, str]]:
    """(a, b) pairs to test among ``learners`` present at one budget, in their order: DAgger vs BC, others vs DAgger."""
    out = [(REFERENCE, BASELINE)] if {REFERENCE, BASELINE} <= set(learners) else []
    if REFERENCE in learners:
        out += [(x, REFERENCE) for x in learners if x not in (REFERENCE, BASELINE)]
    return out


def _by_pair(runs: Sequence[PairedRun], of: Callable[[PairedRun], tuple]) -> dict[tuple[int, int], float]:
    """``of(run)``'s per-episode values keyed by (training run, evaluation seed); a run without seeds
    keys by position (files written before runs kept their seeds, in seed order)."""
    out = {}
    for x in runs:
        values = of(x)
        seeds = x.seeds or tuple(range(len(values)))
        out.update({(x.train_seed, s): v for s, v in zip(seeds, values, strict=True)})
    return out


def _collided(x: PairedRun) -> tuple[bool, ...]:
    return x.collided


def _cost(x: PairedRun) -> tuple[float, ...]:
    return x.cost


def _indexed(a: dict, b: dict) -> tuple[dict[int, float], dict[int, float]]:
    """Both maps re-keyed by one integer per (run, seed) key, the same integer on both sides."""
    index = {k: i for i, k in enumerate(sorted(set(a) | set(b)))}
    return {index[k]: v for k, v in a.items()}, {index[k]: v for k, v in b.items()}


def budget_comparisons(runs: Sequence[PairedRun], *, rng: np.random.Generator) -> dict[str, list[Comparison]]:
    """Per budget (as a string key, for JSON), the paired tests of :func:`pairs_at`: collisions, then cost."""
    out: dict[str, list[Comparison]] = {}
    for budget in sorted({x.budget for x in runs}):
        here = [x for x in runs if x.budget == budget]
        learners = list(dict.fromkeys(x.learner for x in here))
        tests = []
        for a, b in pairs_at(learners):
            mine, theirs = ([x for x in here if x.learner == who] for who in (a, b))
            ca, cb = _indexed(_by_pair(mine, _collided), _by_pair(theirs, _collided))
            tests.append(compare_collisions(a, b, {k: bool(v) for k, v in ca.items()},
                                            {k: bool(v) for k, v in cb.items()}))  # fmt: skip
            ka, kb = _indexed(_by_pair(mine, _cost), _by_pair(theirs, _cost))
            tests.append(compare_means(a, b, "cost", ka, kb, rng=rng))
        out[str(budget)] = tests
    return out
