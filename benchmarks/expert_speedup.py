"""This tree's expert against a base revision's, on the same worlds: identical decisions, and CPU cost.

``drive_il/experts/`` as it is at ``--base`` (default ``main``) is loaded from git into a private
package; the rest of ``drive_il`` (config, worlds, simulator) is this tree's. Each seed is driven by
a pair of experts: at every decision both choose on the same World, their Decisions are compared
field by field, bit for bit (action, label action, every plan field: path, speeds, targets, sequence,
each weighted cost term and the total, the per-first-action costs and collision flags), and this
tree's decision is executed, so the two keep seeing the same worlds while they agree. The order
alternates from decision to decision so that neither always finds the caches the other left.

CPU time (``time.process_time``) of each choose() is summed per round of episodes; with ``--rounds``
above 1 the same seeds are driven again and the best round of each is kept (the machines are shared
and noisy; CPU time is less so than wall time, the ratio still less).

    python benchmarks/expert_speedup.py --scenarios highway,merge --episodes 100 [--rounds 3] [--base main]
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
import importlib
import subprocess
import tempfile
import time
from collections import Counter
from pathlib import Path

import numpy as np

from drive_il.experts.expert import Expert
from drive_il.experts.planner import Plan
from drive_il.policies.base import Observes, Policy
from drive_il.rollout.decision import Decision
from drive_il.rollout.episode import run_episode
from drive_il.scenarios import load_scenario
from drive_il.sim.factory import make_backend

PACKAGE = "drive_il.experts"


def base_experts(rev: str, into: Path) -> type:
    """The ``Expert`` class of ``drive_il/experts/`` at git revision ``rev``, imported as its own package."""
    name = "_base_experts"
    root = into / name
    root.mkdir()
    listing = subprocess.run(
        ["git", "ls-tree", "--name-only", f"{rev}:drive_il/experts/"],
        capture_output=True,
        text=True,
        check=True,
    )
    for file in listing.stdout.split():
        if file.endswith(".py"):
            source = subprocess.run(
                ["git", "show", f"{rev}:drive_il/experts/{file}"], capture_output=True, text=True, check=True
            ).stdout
            (root / file).write_text(source.replace(f"{PACKAGE}.", f"{name}."))
    sys.path.insert(0, str(into))
    return importlib.import_module(f"{name}.expert").Expert


def decision_fields(decision: Decision) -> dict[str, np.ndarray]:
    """Everything a Decision of the expert says, as arrays by name (this tree's ``Plan.arrays``, on either's plan)."""
    out = {
        "action": np.asarray(_plain(decision.action)),
        "label.action": np.asarray(_plain(decision.label.action)),
    }
    out.update({f"plan.{k}": v for k, v in Plan.arrays(decision.label.plan).items()})
    return out


def _plain(action) -> object:
    return [action.acceleration_mps2, action.steering_rad] if hasattr(action, "steering_rad") else int(action)


class Pair(Policy):
    """Two experts on the same worlds: compares their Decisions and times both; the new one acts."""

    name = "expert"
    observes = Observes.WORLD

    def __init__(self, old: Policy, new: Policy) -> None:
        self.experts = {"old": old, "new": new}
        self.cpu_s = Counter()
        self.decisions = 0
        self.identical = Counter()
        self.max_abs = {}
        self.different_actions = 0

    def reset(self, *, seed: int) -> None:
        for expert in self.experts.values():
            expert.reset(seed=seed)

    def choose(self, observation) -> Decision:
        order = ("old", "new") if self.decisions % 2 == 0 else ("new", "old")
        decisions = {}
        for who in order:
            start = time.process_time()
            decisions[who] = self.experts[who].choose(observation)
            self.cpu_s[who] += time.process_time() - start
        self.decisions += 1
        old, new = decision_fields(decisions["old"]), decision_fields(decisions["new"])
        if old.keys() != new.keys():
            raise AssertionError(f"different Decision fields: {sorted(old.keys() ^ new.keys())}")
        for key, value in old.items():
            if value.shape == new[key].shape and np.array_equal(
                value, new[key], equal_nan=value.dtype.kind == "f"
            ):
                self.identical[key] += 1
            elif value.dtype.kind == "f" and value.shape == new[key].shape:
                diff = float(np.nanmax(np.abs(value - new[key]), initial=0.0))
                self.max_abs[key] = max(self.max_abs.get(key, 0.0), diff)
        if not np.array_equal(old["action"], new["action"]):
            self.different_actions += 1
        return decisions["new"]


def compare(scenario_name: str, episodes: int, rounds: int, old_expert: type, budget: dict) -> dict:
    scenario = load_scenario(scenario_name)
    if budget:
        expert = scenario.expert.model_copy(
            update={"budget": scenario.expert.budget.model_copy(update=budget)}
        )
        scenario = scenario.model_copy(update={"expert": expert})
    seeds = scenario.seeds.eval.seeds(episodes)
    best = {"old": float("inf"), "new": float("inf")}
    with make_backend(scenario) as backend:
        for _ in range(rounds):
            pair = Pair(old_expert.for_scenario(scenario), Expert.for_scenario(scenario))
            for seed in seeds:
                run_episode(backend, scenario, pair, int(seed))
            for who in best:
                best[who] = min(best[who], pair.cpu_s[who] / pair.decisions)
    fields = sorted(set(pair.identical) | set(pair.max_abs))
    return {
        "decisions": pair.decisions,
        "different_actions": pair.different_actions,
        "not_identical": {
            k: pair.decisions - pair.identical[k] for k in fields if pair.identical[k] < pair.decisions
        },
        "max_abs_diff": pair.max_abs,
        "old_ms": 1e3 * best["old"],
        "new_ms": 1e3 * best["new"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", default="highway,merge,roundabout,highway-continuous")
    parser.add_argument("--episodes", type=int, default=5, help="evaluation seeds per scenario")
    parser.add_argument(
        "--rounds", type=int, default=1, help="drive the seeds this often; keep the best CPU time"
    )
    parser.add_argument("--base", default="main", help="git revision of the old expert")
    parser.add_argument("--depth", type=int, help="planner budget override: meta-actions planned ahead")
    parser.add_argument("--horizon", type=float, help="planner budget override: look-ahead [s]")
    parser.add_argument("--step", type=float, help="planner budget override: prediction step [s]")
    args = parser.parse_args()
    failed = False
    with tempfile.TemporaryDirectory() as tmp:
        old_expert = base_experts(args.base, Path(tmp))
        print(f"{'scenario':<20} {'decisions':>9} {'old ms':>7} {'new ms':>7} {'old/new':>7}  outputs")
        for name in args.scenarios.split(","):
            overrides = {"depth": args.depth, "horizon_s": args.horizon, "step_s": args.step}
            budget = {k: v for k, v in overrides.items() if v is not None}
            r = compare(name, args.episodes, args.rounds, old_expert, budget)
            same = "all bit-identical" if not r["not_identical"] else f"differ: {r['not_identical']}"
            if r["max_abs_diff"]:
                same += f" max |diff| {r['max_abs_diff']}"
            same += f"; different actions: {r['different_actions']}"
            failed |= r["different_actions"] > 0
            print(
                f"{name:<20} {r['decisions']:>9} {r['old_ms']:>7.2f} {r['new_ms']:>7.2f}"
                f" {r['old_ms'] / r['new_ms']:>7.2f}  {same}",
                flush=True,
            )
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
