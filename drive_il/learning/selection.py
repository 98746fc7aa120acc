"""Distribution matching by Scheffé tournament: pick the student whose occupancy looks like the expert's.

The lecture's section 1 algorithm, over a finite set of candidates and with no reward at all:

1. roll each candidate out in the simulator (the known dynamics) and read its state-action
   pairs back from the logs; the expert's come from its demonstrations;
2. map each pair to a cell of a discretised state-action space (:func:`discretise`), so that an
   occupancy measure is a histogram; an episode that ends early by a collision spends its
   missing steps in one absorbing "ended" cell, which makes d^pi the finite-horizon occupancy;
3. Scheffé sets: for every ordered pair of candidates (i, j), A_ij = {x : p_i(x) > p_j(x)}; the
   witness f = 1_{A_ij} attains ||p_i - p_j||_TV = p_i(A_ij) - p_j(A_ij);
4. choose argmin_i max_{(j, l)} |p_i(A_jl) - q(A_jl)|, q the expert's empirical occupancy.

For comparison the report ranks the same candidates by their validation loss (the card) and by
true evaluation on evaluation seeds: mean cost J of :mod:`.cost` and collision rate.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from drive_il.config import Scenario, SensorKind
from drive_il.errors import ConfigError, Problem
from drive_il.evaluation.records import completed
from drive_il.learning.cost import episode_cost
from drive_il.learning.students import Student, student_factory
from drive_il.recording.dataset import load_dataset
from drive_il.rollout.collection import record_episodes
from drive_il.rollout.executors import Executor
from drive_il.rollout.runner import run_episodes
from drive_il.seed_plan import check_plan, demonstrations, first
from drive_il.sensors.kinematics import EGO_COLUMNS, OTHER_COLUMNS
from drive_il.sim.actions import MetaAction

SPEED_EDGES_MPS = (22.5, 27.5)
"""Ego speed bins: below, between and above the default target speeds 20 / 25 / 30 m/s."""
GAP_EDGES_M = (15.0, 30.0)
"""Bins of the distance to the nearest reported vehicle ahead in the ego's lane (none: the last bin)."""
SAME_LANE_M = 2.0
"""|dy| below which a reported vehicle counts as in the ego's lane [m]."""
LANE_BINS = 3
"""Lanes to the ego's right, clipped to 0, 1, 2+."""
CELLS = LANE_BINS * (len(SPEED_EDGES_MPS) + 1) * (len(GAP_EDGES_M) + 1) * len(MetaAction)
ENDED = CELLS
"""The absorbing cell of steps an episode did not reach because it crashed."""


def discretise(observations: np.ndarray, actions: np.ndarray) -> np.ndarray:
    """Cell index of each kinematics observation ``(N, 1 + K, 7)`` and meta-action ``(N,)``.

    The cell is (lanes to the right 0/1/2+) x (speed < 22.5 / < 27.5 / faster m/s) x (gap to the
    nearest reported vehicle ahead in the ego's lane < 15 / < 30 m / farther or none) x action:
    3 x 3 x 3 x 5 = 135 cells, coarse enough that a few thousand steps fill them, fine enough to
    tell lane choice, speed keeping and following distance apart. Noise is the sensor's own.
    """
    ego = observations[:, 0, :]
    right = np.clip(np.rint(ego[:, EGO_COLUMNS.index("lanes_right")]), 0, LANE_BINS - 1).astype(int)
    speed = np.digitize(ego[:, EGO_COLUMNS.index("speed_mps")], SPEED_EDGES_MPS)
    others = observations[:, 1:, :]
    present = others[..., OTHER_COLUMNS.index("presence")] > 0.5
    dx, dy = others[..., OTHER_COLUMNS.index("dx_m")], others[..., OTHER_COLUMNS.index("dy_m")]
    ahead = np.where(present & (dx > 0) & (np.abs(dy) < SAME_LANE_M), dx, np.inf).min(axis=1)
    gap = np.digitize(ahead, GAP_EDGES_M)
    state = (right * (len(SPEED_EDGES_MPS) + 1) + speed) * (len(GAP_EDGES_M) + 1) + gap
    return state * len(MetaAction) + np.asarray(actions, int)


def occupancy(cells: np.ndarray, episode: np.ndarray, *, horizon_steps: int, crashed: set[int]) -> np.ndarray:
    """Empirical finite-horizon occupancy ``(CELLS + 1,)``: visits per cell over episodes x horizon.

    Each episode counts ``horizon_steps`` steps; the steps a crashed episode (id in ``crashed``)
    did not reach go to :data:`ENDED`.
    """
    counts = np.bincount(cells, minlength=CELLS + 1).astype(np.float64)
    ids, lengths = np.unique(episode, return_counts=True)
    counts[ENDED] += sum(max(horizon_steps - n, 0) for i, n in zip(ids, lengths, strict=True) if i in crashed)
    return counts / max(counts.sum(), 1.0)


def scheffe_sets(candidates: np.ndarray) -> list[tuple[int, int, np.ndarray]]:
    """(i, j, A_ij) for every ordered pair of rows of ``candidates`` ``(m, C)``, A_ij = {p_i > p_j}."""
    m = len(candidates)
    return [(i, j, candidates[i] > candidates[j]) for i in range(m) for j in range(m) if i != j]


def tournament(candidates: np.ndarray, expert: np.ndarray) -> tuple[np.ndarray, list[tuple[int, int]]]:
    """Per candidate, max over the Scheffé sets of |p_i(A) - q(A)|, and the pair whose set attains it."""
    sets = scheffe_sets(candidates)
    if not sets:
        return np.zeros(len(candidates)), [(0, 0)] * len(candidates)
    masks = np.stack([a for _, _, a in sets]).astype(np.float64)
    gaps = np.abs(candidates @ masks.T - (masks @ expert)[None, :])
    best = gaps.argmax(axis=1)
    return gaps.max(axis=1), [sets[b][:2] for b in best]


def plug_in_tv(p: np.ndarray, q: np.ndarray) -> float:
    """0.5 ||p - q||_1 of two histograms (biased upward when cells are many and samples few)."""
    return float(0.5 * np.abs(np.asarray(p) - np.asarray(q)).sum())


def ranks(values: Sequence[float]) -> list[int]:
    """1-based rank of each value, smallest first (ties by order)."""
    order = np.argsort(np.asarray(values, np.float64), kind="stable")
    out = np.empty(len(order), int)
    out[order] = np.arange(1, len(order) + 1)
    return out.tolist()


def spearman(a: Sequence[float], b: Sequence[float]) -> float:
    """Rank correlation of two scores over the same candidates (NaN for fewer than 3)."""
    if len(a) < 3:
        return float("nan")
    return float(np.corrcoef(ranks(a), ranks(b))[0, 1])


@dataclass(frozen=True)
class Candidate:
    folder: str
    tv_gap: float
    """The tournament score: max over Scheffé sets of |p_i(A) - q(A)|."""
    witness: tuple[int, int]
    plug_in_tv: float
    on_policy_disagreement: float
    """Share of its own states where it differs from the expert's label (DAgger's quantity)."""
    val_loss: float | None
    eval_cost: float
    eval_cost_std: float
    eval_collision_rate: float


def _crashed(chunks) -> set[int]:
    """Episode ids (in load order) that ended in a collision."""
    records = [r for c in chunks for r in c.records if r.started]  # as numbered in the log
    return {i for i, r in enumerate(records) if r.collided}


def _expert_occupancy(
    demos: Sequence[Path], scenario: Scenario, horizon: int
) -> tuple[np.ndarray, int, list[int]]:
    """The demonstrations' occupancy, their episode count and their seeds."""
    data = load_dataset(demos, world_hash=scenario.world_hash(), labelled_only=False)
    cells = discretise(data.observations, data.executed_meta)
    seeds = np.unique(data.seed).tolist()
    return occupancy(cells, data.episode, horizon_steps=horizon, crashed=set()), len(data.episodes), seeds


def select(
    scenario: Scenario,
    *,
    candidates: Sequence[Path],
    demos: Sequence[Path],
    out_dir: Path,
    episodes: int,
    eval_episodes: int,
    executor: Executor | None = None,
    on_event: Callable[[str], None] = lambda message: None,
) -> dict:
    """Run the tournament and the comparison rankings; returns the JSON-ready result."""
    if scenario.sensor.type is not SensorKind.KINEMATICS:
        raise ConfigError(
            [Problem(scenario.name, "sensor.type", "select discretises the kinematics sensor only")]
        )
    if len(candidates) < 2:
        raise ConfigError([Problem("CANDIDATE", "", "give at least 2 candidate student folders")])
    # Choosing a candidate is tuning: its roll-outs drive validation seeds, never training or evaluation ones.
    rollouts = first(scenario.seeds, "validation", episodes, "candidate roll-outs", "--episodes")
    evaluations = first(scenario.seeds, "eval", eval_episodes, "evaluations", "--eval-episodes")
    students = [Student.load(c, scenario=scenario) for c in candidates]
    horizon = scenario.timing.decisions_per_episode
    expert, demo_episodes, demo_seeds = _expert_occupancy(demos, scenario, horizon)
    check_plan([demonstrations(demo_seeds, sized_by="--demos"), rollouts, evaluations], scenario.seeds,
               source=scenario.source)  # fmt: skip
    seeds, eval_seeds = list(rollouts.seeds), list(evaluations.seeds)
    occupancies, rows = [], []
    for k, (folder, student) in enumerate(zip(candidates, students, strict=True)):
        factory = student_factory(folder)
        chunks = record_episodes(scenario, factory, seeds, out_dir / f"candidate_{k}.mcap", executor=executor)
        data = load_dataset([c.path for c in chunks], world_hash=scenario.world_hash(), labelled_only=False)
        occupancies.append(
            occupancy(
                discretise(data.observations, data.executed_meta),
                data.episode,
                horizon_steps=horizon,
                crashed=_crashed(chunks),
            )
        )
        disagreement = float((data.executed_meta != data.label_meta).mean()) if len(data) else float("nan")
        records = completed(run_episodes(scenario, factory, eval_seeds, executor=executor))
        costs = np.array([episode_cost(r, scenario, horizon_steps=horizon) for r in records])
        rows.append((folder, student, disagreement, costs, np.mean([r.collided for r in records])))
        on_event(f"{folder}: rolled out {episodes} episodes, evaluated {eval_episodes}")
    gaps, witnesses = tournament(np.stack(occupancies), expert)
    result = [
        Candidate(
            folder=str(folder),
            tv_gap=float(gaps[k]),
            witness=witnesses[k],
            plug_in_tv=plug_in_tv(occupancies[k], expert),
            on_policy_disagreement=disagreement,
            val_loss=student.card.get("training", {}).get("val_loss"),
            eval_cost=float(costs.mean()),
            eval_cost_std=float(costs.std(ddof=1)) if len(costs) > 1 else 0.0,
            eval_collision_rate=float(collisions),
        )
        for k, (folder, student, disagreement, costs, collisions) in enumerate(rows)
    ]
    return summarize(result, demo_episodes=demo_episodes, episodes=episodes, eval_episodes=eval_episodes)


def summarize(result: list[Candidate], *, demo_episodes: int, episodes: int, eval_episodes: int) -> dict:
    tv = [c.tv_gap for c in result]
    cost = [c.eval_cost for c in result]
    val = [c.val_loss if c.val_loss is not None else np.inf for c in result]
    return {
        "candidates": [asdict(c) for c in result],
        "chosen": result[int(np.argmin(tv))].folder,
        "truly_best": result[int(np.argmin(cost))].folder,
        "rank_by_tv": ranks(tv),
        "rank_by_val_loss": ranks(val),
        "rank_by_eval_cost": ranks(cost),
        "spearman_tv_vs_eval_cost": spearman(tv, cost),
        "spearman_val_loss_vs_eval_cost": spearman(val, cost),
        "demo_episodes": demo_episodes,
        "rollout_episodes": episodes,
        "eval_episodes": eval_episodes,
        "cost": "sum over the horizon of the task cost (the scenario's cost: section, each step in [0, 1)), a collision costing 1 per missing step (learning/cost.py)",
        "cells": CELLS + 1,
    }
