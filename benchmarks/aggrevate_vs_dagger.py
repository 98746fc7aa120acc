"""AggreVaTe against DAgger at equal expert compute, on the same seeds, with paired tests.

Both learners start from the same expert demonstrations and run ``--rounds`` rounds; DAgger drives
``--dagger-episodes`` episodes a round and the expert labels every state, AggreVaTe drives
``--aggrevate-episodes`` a round and prices every ``aggrevate.query_every_steps``-th state by
``aggrevate.rollout_steps``-decision roll-outs of each meta-action (the task cost of
:mod:`drive_il.learning.cost`). Expert compute is what ``rounds.json`` counts: ``expert_s`` (the
expert's decision time, AggreVaTe's roll-outs included) and the expert decisions (visited states,
plus one per roll-out step for AggreVaTe); pick ``--aggrevate-episodes`` so they match. Both final
students then drive the same seeds (``--seeds validation`` to tune, ``eval`` once at the end):
Wilson intervals, exact McNemar on collisions, a paired bootstrap of the cost. Then why AggreVaTe
wins or loses: how often the expert's own action is the cheapest of the five roll-outs at the states
AggreVaTe priced, how often all five cost the same (no signal), and the mean advantage spread.

    PYTHONPATH=. python -m benchmarks.aggrevate_vs_dagger highway --out logs/avd --seeds validation
"""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict
from pathlib import Path

import numpy as np

from drive_il.evaluation.metrics import wilson_interval
from drive_il.evaluation.paired import compare_collisions, compare_means
from drive_il.evaluation.records import completed
from drive_il.learning.aggrevate import aggrevate_learner, soft_targets
from drive_il.learning.cost import episode_cost
from drive_il.learning.dagger import run_dagger
from drive_il.learning.students import student_factory
from drive_il.policies.registry import policy_factory
from drive_il.recording.dataset import load_dataset
from drive_il.rollout.collection import record_episodes
from drive_il.rollout.executors import ExecutorKind, open_executor
from drive_il.rollout.runner import run_episodes
from drive_il.scenarios import load_scenario


def cost_to_go_diagnostics(costs: np.ndarray, labels: np.ndarray, *, temperature: float) -> dict:
    """What the roll-outs told the student at ``(S, 5)`` priced states with expert labels ``(S,)``:
    how often the expert's action is the cheapest, and the soft-argmin target's weight on it."""
    rows = np.arange(len(labels))
    target = soft_targets(costs - costs[rows, labels][:, None], temperature=temperature)
    best = costs.min(axis=1)
    own = costs[rows, labels]
    spread = costs.max(axis=1) - best
    return {
        "priced_states": len(labels),
        "expert_action_cheapest": float(np.mean(own <= best + 1e-9)),
        "all_five_equal": float(np.mean(spread <= 1e-9)),
        "some_action_collides": float(np.mean(costs.max(axis=1) >= 1.0)),
        "expert_action_collides": float(np.mean(own >= 1.0)),
        "mean_excess_of_expert_action": float(np.mean(own - best)),
        "median_spread": float(np.median(spread)),
        "soft_target_on_expert_action": float(target[rows, labels].mean()),
        "soft_target_on_expert_action_no_collision": float(
            target[rows, labels][costs.max(axis=1) < 1.0].mean()
        ),
    }


def _spent(rounds: list[dict]) -> dict:
    """Expert compute of rounds 1..R as ``rounds.json`` counts it (round 0, the shared demonstrations, left out)."""
    return {
        "expert_s": sum(r["expert_s"] for r in rounds),
        "visited_states": sum(r["visited_states"] for r in rounds),
        "rollout_steps": sum(r["rollout_steps"] for r in rounds),
        "expert_decisions": sum(r["visited_states"] + r["rollout_steps"] for r in rounds),
        "labels": rounds[-1]["labels"],
        "collection_collisions": sum(r["collisions"] for r in rounds),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario")
    parser.add_argument("--out", required=True, type=Path)
    parser.add_argument("--demo-episodes", type=int, default=40)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--dagger-episodes", type=int, default=20, help="DAgger roll-outs per round")
    parser.add_argument("--aggrevate-episodes", type=int, default=4, help="AggreVaTe roll-outs per round")
    parser.add_argument("--rollout-steps", type=int, default=None, help="override aggrevate.rollout_steps")
    parser.add_argument("--query-every", type=int, default=None, help="override aggrevate.query_every_steps")
    parser.add_argument("--temperature", type=float, default=None, help="override aggrevate.temperature")
    parser.add_argument("--seeds", choices=("validation", "eval"), default="validation")
    parser.add_argument("--eval-episodes", type=int, default=50)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--reuse-dagger", type=Path, default=None,
                        help="an earlier --out: its demonstrations and DAgger students (same options)")  # fmt: skip
    args = parser.parse_args()
    base = load_scenario(args.scenario)
    overrides = {k: v for k, v in (("rollout_steps", args.rollout_steps), ("query_every_steps", args.query_every),
                                   ("temperature", args.temperature)) if v is not None}  # fmt: skip
    base = base.model_copy(update={"aggrevate": base.aggrevate.model_copy(update=overrides)})
    executor = open_executor(ExecutorKind.POOL, workers=args.workers)
    out = args.out
    demo_seeds = base.seeds.train.seeds(args.demo_episodes)
    spent, students = {}, {}
    if args.reuse_dagger is not None:
        demos = sorted(args.reuse_dagger.glob("demos_part*.mcap"))
        rounds = json.loads((args.reuse_dagger / "dagger" / "rounds.json").read_text())[1:]
        spent["dagger"] = _spent(rounds)
        students["dagger"] = args.reuse_dagger / "dagger" / f"policy_{args.rounds}"
    else:
        chunks = record_episodes(
            base, policy_factory("expert"), demo_seeds, out / "demos.mcap", executor=executor
        )
        demos = [c.path for c in chunks]
    for name, per_round in (("dagger", args.dagger_episodes), ("aggrevate", args.aggrevate_episodes)):
        if name in students:
            continue
        cfg = base.dagger.model_copy(update={"rounds": args.rounds, "episodes_per_round": per_round})
        scenario = base.model_copy(update={"dagger": cfg})
        learner = aggrevate_learner(scenario) if name == "aggrevate" else None
        result = run_dagger(scenario, out_dir=out / name, demos=demos, demo_seeds=demo_seeds, executor=executor,
                            learner=learner, on_event=print)  # fmt: skip
        spent[name] = _spent([asdict(r) for r in result.rounds[1:]])
        students[name] = out / name / f"policy_{args.rounds}"
        print(name, spent[name])
    seeds = (base.seeds.validation if args.seeds == "validation" else base.seeds.eval).seeds(
        args.eval_episodes
    )
    h = base.timing.decisions_per_episode
    collided, cost, summary = {}, {}, {}
    students["bc"] = students["dagger"].parent / "policy_0"  # round 0: BC on the shared demonstrations
    for name, folder in students.items():
        records = completed(run_episodes(base, student_factory(folder), seeds, executor=executor))
        collided[name] = {r.seed: r.collided for r in records}
        cost[name] = {r.seed: episode_cost(r, base, horizon_steps=h) for r in records}
        k, n = sum(collided[name].values()), len(records)
        summary[name] = {"collisions": k, "n": n, "rate": k / n, "wilson95": wilson_interval(k, n),
                         "mean_cost": float(np.mean(list(cost[name].values())))}  # fmt: skip
        print(name, summary[name])
    tests = []
    for a, b in (("aggrevate", "dagger"), ("aggrevate", "bc"), ("dagger", "bc")):
        tests.append(compare_collisions(a, b, collided[a], collided[b]))
        tests.append(compare_means(a, b, "cost", cost[a], cost[b], rng=np.random.default_rng(0)))
    data = load_dataset(sorted((out / "aggrevate").glob("round_*_part*.mcap")))
    priced = np.isfinite(data.cost_to_go).all(axis=1)
    why = cost_to_go_diagnostics(
        np.asarray(data.cost_to_go[priced], float),
        np.asarray(data.label_meta[priced], int),
        temperature=base.aggrevate.temperature,
    )
    doc = {"scenario": base.name, "seeds": args.seeds, "aggrevate": base.aggrevate.model_dump(mode="json"),
           "rounds": args.rounds, "demo_episodes": args.demo_episodes, "expert_compute": spent,
           "evaluation": summary, "comparisons": [asdict(c) for c in tests], "cost_to_go": why}  # fmt: skip
    (out / "aggrevate_vs_dagger.json").write_text(json.dumps(doc, indent=2, default=float))
    for c in tests:
        extra = (
            f"only a {c.only_a}, only b {c.only_b}"
            if c.only_a is not None
            else f"diff {c.difference:+.3f} {c.ci95}"
        )
        print(
            f"{c.a} vs {c.b} {c.metric} ({c.test}): n={c.n}, {c.value_a:.3f} vs {c.value_b:.3f}, {extra}, p {c.p_text}"
        )
    print("cost-to-go at AggreVaTe's priced states:", why)
    print(f"drive-il report {out} renders it (verdict, why, paired tests)")
    executor.close()


if __name__ == "__main__":
    main()
