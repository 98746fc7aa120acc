"""The main job once per network seed, pooled: what the job does across the labels it happens to collect.

``student.seed`` changes the round students, so each run's roll-outs, and so its labels, are another draw.
On the highway scenario with final ensembles, three runs' DAgger students crashed in 5, 10 and 10 of 300
validation episodes (README, status): one run cannot tell what the job does, nor rank two settings of it.
This runs ``drive-il run`` for each ``--seeds`` K into ``OUT/seed_K`` (a killed run resumes with
``--resume``), then prints each run's final DAgger and BC students and the expert, and all runs pooled:
Wilson intervals over every episode, and DAgger against BC paired over every (run, episode seed) pair
(one exact McNemar). Give it a scenario whose ``seeds.eval`` are validation seeds for anything tuned on.

    python benchmarks/job_seeds.py logs/highway-val.yaml --seeds 0,1,2 --out logs/job-seeds --workers 2
"""

from __future__ import annotations

import os
import sys

sys.path[:] = [  # benchmarks/logging.py would shadow the standard library's logging
    p for p in sys.path if os.path.abspath(p or os.curdir) != os.path.dirname(os.path.abspath(__file__))
]

import argparse
from collections.abc import Mapping, Sequence
from pathlib import Path

from drive_il.cli.options import parse_seed_list
from drive_il.errors import DriveILError
from drive_il.evaluation.metrics import wilson_interval
from drive_il.evaluation.paired import compare_collisions, compare_pooled
from drive_il.evaluation.run_folder import PolicyResult, Run, load_run
from drive_il.learning.pipeline import run_job
from drive_il.rollout.executors import InProcess, ProcessPool
from drive_il.scenarios import load_scenario


def _rate(collided: Sequence[bool], speeds: Sequence[float], expert_speed: float | None) -> str:
    n, k = len(collided), sum(collided)
    lo, hi = wilson_interval(k, n)
    speed = sum(speeds) / len(speeds) if speeds else float("nan")
    share = f" ({speed / expert_speed:.1%} of the expert's)" if expert_speed else ""
    return f"{k}/{n} collisions [{100 * lo:.1f}, {100 * hi:.1f}], {speed:.2f} m/s{share}"


def _of(policies: Sequence[PolicyResult]) -> tuple[list[bool], list[float]]:
    """Every driven episode's collision flag and mean speed, over the runs' copies of one policy."""
    episodes = [e for p in policies for e in p.driven]
    return [e.collided for e in episodes], [e.mean_speed_mps for e in episodes]


def summary(runs: Mapping[int, Run]) -> list[str]:
    """One line per run (``network seed K: ...``), then the runs pooled, DAgger paired with BC."""
    lines = []
    for seed, run in runs.items():
        expert = run.policies["expert"].summary.mean_speed_mps
        c = compare_collisions("dagger", "bc", run.dagger.collided_by_seed, run.bc.collided_by_seed)
        lines.append(
            f"network seed {seed}: DAgger {_rate(*_of([run.dagger]), expert)}; BC {_rate(*_of([run.bc]), expert)}; "
            f"only DAgger crashed on {c.only_a}, only BC on {c.only_b}, McNemar p = {c.p_value:.3f}"
        )
    experts = _of([r.policies["expert"] for r in runs.values()])
    expert = sum(experts[1]) / len(experts[1])
    c = compare_pooled(
        "dagger", "bc",
        {k: r.dagger.collided_by_seed for k, r in runs.items()}, {k: r.bc.collided_by_seed for k, r in runs.items()},
    )  # fmt: skip
    lines += [
        f"pooled over {len(runs)} runs: expert {_rate(*experts, None)}",
        f"pooled: DAgger {_rate(*_of([r.dagger for r in runs.values()]), expert)}",
        f"pooled: BC {_rate(*_of([r.bc for r in runs.values()]), expert)}",
        f"pooled, n = {c.n}: only DAgger crashed on {c.only_a}, only BC on {c.only_b}, McNemar p = {c.p_value:.4f}",
    ]
    return lines


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", help="a scenario name or file (its seeds.eval: validation seeds for tuning)")
    ap.add_argument("--seeds", required=True, help="network seeds (student.seed), comma-separated")
    ap.add_argument("--out", type=Path, required=True, help="one run folder per seed: OUT/seed_K")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--resume", action="store_true", help="continue the runs already in --out")
    args = ap.parse_args()
    try:
        seeds = parse_seed_list(args.seeds)
    except ValueError as e:
        print(f"--seeds {e}", file=sys.stderr)
        return 2
    try:
        scenario = load_scenario(args.scenario)
        runs = {}
        with ProcessPool(workers=args.workers) if args.workers > 1 else InProcess() as executor:
            for seed in seeds:
                student = scenario.student.model_copy(update={"seed": seed})
                out = args.out / f"seed_{seed}"
                run_job(scenario.model_copy(update={"student": student}), out, executor=executor,
                        resume=args.resume and out.exists())  # fmt: skip
                runs[seed] = load_run(out)
    except DriveILError as e:
        print(e, file=sys.stderr)
        return 2
    print("\n".join(summary(runs)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
