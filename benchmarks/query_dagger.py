"""Query-efficient DAgger against label-every-state DAgger at equal expert labels, on one seed range.

Both learners start from the same expert demonstrations (training seeds) and run the same rounds;
``all`` (the scenario's DAgger) drives ``--episodes-per-round`` roll-outs a round and labels every
state, the query learner (``--mode``) drives ``--spread`` times as many and, for ``budget``, asks the
expert for as many labels a round as ``all`` could (roll-outs x decisions). Then both final students
drive the same ``--episodes`` seeds of ``--seed-range`` (validation to tune, eval once) and the script
prints each one's labels, expert seconds, collision rate with its 95% Wilson interval, mean speed, and
the exact McNemar test on the discordant seeds. Folders in ``--out`` are reused (demos, the ``all`` run,
each evaluation), so a sweep over query settings trains ``all`` once.

    nice -n 10 python benchmarks/query_dagger.py highway --seed-range validation --episodes 200 \\
        --mode budget --spread 3 --workers 2 --out logs/query/val
"""

from __future__ import annotations

import os
import sys

sys.path[:] = [  # benchmarks/logging.py would shadow the standard library's logging
    p for p in sys.path if os.path.abspath(p or os.curdir) != os.path.dirname(os.path.abspath(__file__))
]

import argparse
import json
import time
from pathlib import Path

import numpy as np

from drive_il.config import BetaSchedule, QueryMode
from drive_il.evaluation.metrics import wilson_interval
from drive_il.evaluation.paired import compare_collisions
from drive_il.evaluation.records import completed
from drive_il.learning.dagger import run_dagger
from drive_il.learning.students import student_factory
from drive_il.policies.registry import policy_factory
from drive_il.rollout.collection import record_episodes
from drive_il.rollout.executors import InProcess, ProcessPool
from drive_il.rollout.runner import run_episodes
from drive_il.scenarios import load_scenario


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario")
    ap.add_argument("--seed-range", choices=("validation", "eval"), required=True)
    ap.add_argument("--episodes", type=int, default=200)
    ap.add_argument("--demos", type=int, default=20)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--episodes-per-round", type=int, default=40)
    ap.add_argument(
        "--mode", choices=[m.value for m in QueryMode if m is not QueryMode.ALL], default="budget"
    )
    ap.add_argument("--spread", type=int, default=3, help="query learner's roll-outs per round / all's")
    ap.add_argument("--budget-share", type=float, default=1.0, help="budget: share of all's labels a round")
    ap.add_argument("--entropy", type=float, default=0.5, help="uncertain: query_entropy_nats")
    ap.add_argument("--risk", type=float, default=0.02, help="risky: query_risk")
    ap.add_argument("--query-beta", choices=[b.value for b in BetaSchedule], default="zero")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args()
    scenario = load_scenario(args.scenario)
    h = scenario.timing.decisions_per_episode
    base = scenario.dagger.model_copy(
        update={
            "rounds": args.rounds,
            "demo_episodes": args.demos,
            "episodes_per_round": args.episodes_per_round,
        }
    )
    mode = QueryMode(args.mode)
    query = {"query": mode, "beta": BetaSchedule(args.query_beta),
             "episodes_per_round": args.episodes_per_round * args.spread,
             "query_entropy_nats": args.entropy, "query_risk": args.risk}  # fmt: skip
    if mode is QueryMode.BUDGET:
        query["query_budget"] = round(args.budget_share * args.episodes_per_round * h)
    name = f"{mode.value}_x{args.spread}_b{args.budget_share:g}_e{args.entropy:g}_r{args.risk:g}_{args.query_beta}"
    ranges = {"validation": scenario.seeds.validation, "eval": scenario.seeds.eval}
    seeds = ranges[args.seed_range].seeds(args.episodes)
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    executor = ProcessPool(workers=args.workers) if args.workers > 1 else InProcess()
    with executor:
        demos = sorted(out.glob("demos_part*.mcap"))
        if not demos:
            chunks = record_episodes(scenario, policy_factory("expert"), scenario.seeds.train.seeds(args.demos),
                                     out / "demos.mcap", executor=executor)  # fmt: skip
            demos = [c.path for c in chunks]
        rows = {}
        for label, dagger in (("all", base), (name, base.model_copy(update=query))):
            folder = out / label
            if (
                not (folder / "rounds.json").exists()
                or len(json.loads((folder / "rounds.json").read_text())) <= args.rounds
            ):
                t0 = time.perf_counter()
                run_dagger(scenario.model_copy(update={"dagger": dagger}), out_dir=folder, demos=demos,
                           executor=executor, on_event=lambda m, label=label: print(f"  {label}: {m}", flush=True))  # fmt: skip
                print(f"{label}: trained in {time.perf_counter() - t0:.0f} s", flush=True)
            rows[label] = _evaluate(scenario, folder, args.rounds, seeds, args.seed_range, executor)
    _print(rows, args, seeds)
    return 0


def _evaluate(scenario, folder: Path, rounds: int, seeds: list[int], seed_range: str, executor) -> dict:
    """The final student's per-seed collisions and speeds on ``seeds`` (cached in the folder)."""
    cache = folder / f"eval_{seed_range}_{seeds[0]}_{len(seeds)}.json"
    if not cache.exists():
        records = completed(
            run_episodes(scenario, student_factory(folder / f"policy_{rounds}"), seeds, executor=executor)
        )
        cache.write_text(
            json.dumps({str(r.seed): [bool(r.collided), float(np.mean(r.speed_mps))] for r in records})
        )
    per_seed = {int(k): v for k, v in json.loads(cache.read_text()).items()}
    stats = json.loads((folder / "rounds.json").read_text())
    return {"per_seed": per_seed, "rounds": stats}


def _print(rows: dict, args, seeds: list[int]) -> None:
    (a, ra), (b, rb) = rows.items()
    print(f"\n{args.seed_range} seeds {seeds[0]}..{seeds[-1]} ({len(seeds)} episodes)")
    for label, r in rows.items():
        print(
            f"{label}: round  visited  expert_labels  expert_s  cumulative labels  collisions in collection"
        )
        for s in r["rounds"]:
            print(f"    {s['round']:>5}  {s['visited_states']:>7}  {s['expert_labels']:>13}  {s['expert_s']:8.1f}"
                  f"  {s['labels']:>17}  {s['collisions']:>3}/{s['episodes']}")  # fmt: skip
    for label, r in rows.items():
        flags = [v[0] for v in r["per_seed"].values()]
        k, n = sum(flags), len(flags)
        lo, hi = wilson_interval(k, n)
        labels = r["rounds"][-1]["labels"]
        expert_s = sum(s["expert_s"] for s in r["rounds"][1:])
        speed = np.mean([v[1] for v in r["per_seed"].values()])
        print(f"{label:<40} labels {labels:>6}  rounds' expert {expert_s:6.1f} s  collisions {k}/{n} = {k / n:.1%} "
              f"[{lo:.1%}, {hi:.1%}]  speed {speed:.2f} m/s")  # fmt: skip
    c = compare_collisions(
        b, a, {s: v[0] for s, v in rb["per_seed"].items()}, {s: v[0] for s, v in ra["per_seed"].items()}
    )
    print(
        f"McNemar exact ({b} vs {a}): n {c.n}, only {b} collided {c.only_a}, only {a} collided {c.only_b}, p {c.p_text}"
    )


if __name__ == "__main__":
    raise SystemExit(main())
