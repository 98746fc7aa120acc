"""The one cost the theory modules score with: negated reward, made a cost in [0, 1] per decision.

AggreVaTe's cost-to-go, the horizon experiment's J(expert) - J(student) and the Scheffé
selection's "true" ranking all use it, so their numbers are in the same units:

    c_t = 1 - clip(r_t, 0, 1)            r_t the backend's reward (highway-env normalises it to [0, 1])

and a collision is absorbing: every decision left until the horizon costs 1, the most a step
can. Without that, crashing early would be *cheap* (fewer steps to pay for), the wrong way
round. Episodes that end for another reason (time limit, task done) pay nothing afterwards.
"""

from __future__ import annotations

import numpy as np

from drive_il.evaluation.records import EpisodeRecord


def step_costs(rewards: np.ndarray) -> np.ndarray:
    """Per-decision costs ``1 - clip(r, 0, 1)``."""
    return 1.0 - np.clip(np.asarray(rewards, np.float64), 0.0, 1.0)


def horizon_cost(rewards: np.ndarray, *, collided: bool, horizon_steps: int) -> float:
    """Summed cost over ``horizon_steps`` decisions; after a collision every missing step costs 1."""
    costs = step_costs(rewards)[:horizon_steps]
    missing = horizon_steps - len(costs) if collided else 0
    return float(costs.sum() + max(missing, 0))


def episode_cost(record: EpisodeRecord, *, horizon_steps: int) -> float:
    """J of one driven episode: :func:`horizon_cost` of its rewards."""
    return horizon_cost(record.reward, collided=record.collided, horizon_steps=horizon_steps)
