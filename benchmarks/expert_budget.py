"""The expert's cost/quality curve: the same seeds driven under several compute budgets.

Each row is one planner budget (sequence depth -> 5**depth candidates, horizon,
prediction step); all rows drive the same evaluation seeds of one scenario in
one run, so the decision-time column is comparable across rows (the ratio to
the cheapest row is printed; absolute times are noisy on shared machines).

    python benchmarks/expert_budget.py --scenario highway --episodes 30
"""

from __future__ import annotations

import os
import sys

# benchmarks/logging.py shares its name with the standard library module; when a script here
# runs, its folder comes first on the path, so take it off before anything imports logging.
sys.path[:] = [
    p for p in sys.path if os.path.abspath(p or os.curdir) != os.path.dirname(os.path.abspath(__file__))
]

import argparse
import itertools
from functools import partial

from drive_il.config import Scenario
from drive_il.evaluation.metrics import summarize
from drive_il.experts.expert import Expert
from drive_il.rollout.executors import ExecutorKind, open_executor
from drive_il.rollout.runner import run_episodes
from drive_il.scenarios import load_scenario


def _expert(scenario: Scenario) -> Expert:
    return Expert.for_scenario(scenario)


def _with_budget(scenario: Scenario, *, depth: int, horizon_s: float, step_s: float) -> Scenario:
    budget = scenario.expert.budget.model_copy(
        update={"depth": depth, "horizon_s": horizon_s, "step_s": step_s}
    )
    return scenario.model_copy(update={"expert": scenario.expert.model_copy(update={"budget": budget})})


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="highway")
    parser.add_argument("--episodes", type=int, default=30)
    parser.add_argument("--depths", default="1,2,3")
    parser.add_argument("--horizons", default="4,8")
    parser.add_argument("--step", type=float, default=0.25)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    base = load_scenario(args.scenario)
    seeds = base.seeds.eval.seeds(args.episodes)
    rows = []
    budgets = itertools.product(map(int, args.depths.split(",")), map(float, args.horizons.split(",")))
    with open_executor(ExecutorKind.POOL, workers=args.workers) as pool:
        for depth, horizon in budgets:
            scenario = _with_budget(base, depth=depth, horizon_s=horizon, step_s=args.step)
            summary = summarize(run_episodes(scenario, partial(_expert), seeds, executor=pool))
            rows.append((depth, horizon, summary))
    cheapest = min(s.decision_ms_mean for _, _, s in rows)
    print(f"{args.scenario}, {args.episodes} episodes, prediction step {args.step} s")
    header = f"{'depth':>5} {'candidates':>10} {'horizon [s]':>11} {'collisions':>10} {'speed [m/s]':>11}"
    print(header + f" {'decide ms mean/p95':>19} {'cost x':>7}")
    for depth, horizon, s in rows:
        print(
            f"{depth:>5} {5**depth:>10} {horizon:>11.0f} {s.collision_rate:>10.1%} {s.mean_speed_mps:>11.2f}"
            f" {s.decision_ms_mean:>9.1f}/{s.decision_ms_p95:<9.1f} {s.decision_ms_mean / cheapest:>7.1f}"
        )


if __name__ == "__main__":
    main()
