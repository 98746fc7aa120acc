"""The main job once per network seed, pooled: what the job does across the labels it happens to collect.

``student.seed`` changes the round students, so each run's roll-outs, and so its labels, are another draw.
On the highway scenario with final ensembles, three runs' DAgger students crashed in 5, 10 and 10 of 300
validation episodes (README, status): one run cannot tell what the job does, nor rank two settings of it.
This runs ``drive-il run`` for each ``--seeds`` K into ``OUT/seed_K`` (a killed run resumes with
``--resume``), then prints each run's final DAgger and BC students and the expert, and all runs pooled:
Wilson intervals over every episode, and DAgger against BC paired over every (run, episode seed) pair
(one exact McNemar). Give it a scenario whose ``seeds.eval`` are validation seeds for anything tuned on.

``--against OTHER`` ranks two settings of the job: each run's final DAgger student is paired with the
final DAgger student of ``OTHER/seed_K``, the same network seed's run of the other setting (made by this
script with another scenario file, on the same ``seeds.eval``), per run and pooled over the runs. Why
pooled: one run's labels are one draw, and on the highway scenario one run of a setting differed from
another by 9 against 17 crashes of 600 (README, status).

    python benchmarks/job_seeds.py logs/highway-val.yaml --seeds 0,1,2 --out logs/job-seeds --workers 2
    python benchmarks/job_seeds.py logs/variant.yaml --seeds 0,1,2 --out logs/variant --against logs/job-seeds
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

import numpy as np

from drive_il.cli.options import parse_seed_list
from drive_il.errors import DriveILError
from drive_il.evaluation.metrics import wilson_interval
from drive_il.evaluation.paired import compare_collisions, compare_means, compare_pooled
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


def load_against(other: Path, seeds: Sequence[int]) -> dict[int, Run]:
    """``other/seed_K`` for every K in ``seeds``, each a finished run with a final DAgger student."""
    runs = {}
    for seed in seeds:
        folder = other / f"seed_{seed}"
        if not folder.is_dir():
            raise DriveILError(
                f"--against {other}: no run {folder.name} (it holds the runs of job_seeds.py --out)"
            )
        run = load_run(folder)
        if run.dagger is None:
            raise DriveILError(
                f"--against {other}: {folder.name} has no final DAgger student yet (--resume it)"
            )
        runs[seed] = run
    return runs


def against(runs: Mapping[int, Run], others: Mapping[int, Run], where: str) -> list[str]:
    """Each run's final DAgger student against the other setting's of the same network seed, then pooled.

    Collisions by exact McNemar on the episode seeds both drove, mean speed by a paired bootstrap
    (``this - that``, seeded: the same runs print the same lines).
    """
    lines = []
    for seed, run in runs.items():
        this, that = run.dagger, others[seed].dagger
        c = compare_collisions("this", "that", this.collided_by_seed, that.collided_by_seed)
        if c.n == 0:
            raise DriveILError(f"--against {where}: seed_{seed}'s final students drove no episode seed in common "
                               "(give both scenarios the same seeds.eval)")  # fmt: skip
        s = compare_means("this", "that", "mean_speed_mps", this.speed_by_seed(), that.speed_by_seed(),
                          rng=np.random.default_rng(seed))  # fmt: skip
        lines.append(
            f"against {where}/seed_{seed}, n = {c.n}: DAgger {round(c.value_a * c.n)} vs {round(c.value_b * c.n)} "
            f"collisions, only this crashed on {c.only_a}, only that on {c.only_b}, McNemar p = {c.p_value:.3f}; "
            f"speed {s.value_a:.2f} vs {s.value_b:.2f} m/s, {s.difference:+.2f} [{s.ci95[0]:+.2f}, {s.ci95[1]:+.2f}]"
        )
    c = compare_pooled("this", "that", {k: r.dagger.collided_by_seed for k, r in runs.items()},
                       {k: others[k].dagger.collided_by_seed for k in runs})  # fmt: skip
    s = compare_means(
        "this", "that", "mean_speed_mps",
        {(k, e): v for k, r in runs.items() for e, v in r.dagger.speed_by_seed().items()},
        {(k, e): v for k in runs for e, v in others[k].dagger.speed_by_seed().items()},
        rng=np.random.default_rng(0),
    )  # fmt: skip
    lines.append(
        f"against {where}, pooled over {len(runs)} runs, n = {c.n}: DAgger {round(c.value_a * c.n)} vs "
        f"{round(c.value_b * c.n)} collisions, only this crashed on {c.only_a}, only that on {c.only_b}, "
        f"McNemar p = {c.p_value:.4f}; speed {s.value_a:.2f} vs {s.value_b:.2f} m/s, {s.difference:+.2f} "
        f"[{s.ci95[0]:+.2f}, {s.ci95[1]:+.2f}]"
    )
    return lines


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", help="a scenario name or file (its seeds.eval: validation seeds for tuning)")
    ap.add_argument("--seeds", required=True, help="network seeds (student.seed), comma-separated")
    ap.add_argument("--out", type=Path, required=True, help="one run folder per seed: OUT/seed_K")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--resume", action="store_true", help="continue the runs already in --out")
    ap.add_argument("--against", type=Path, help="pair each run's final DAgger student with OTHER/seed_K's")
    args = ap.parse_args()
    try:
        seeds = parse_seed_list(args.seeds)
    except ValueError as e:
        print(f"--seeds {e}", file=sys.stderr)
        return 2
    try:
        scenario = load_scenario(args.scenario)
        others = load_against(args.against, seeds) if args.against else None
        runs = {}
        with ProcessPool(workers=args.workers) if args.workers > 1 else InProcess() as executor:
            for seed in seeds:
                student = scenario.student.model_copy(update={"seed": seed})
                out = args.out / f"seed_{seed}"
                run_job(scenario.model_copy(update={"student": student}), out, executor=executor,
                        resume=args.resume and out.exists())  # fmt: skip
                runs[seed] = load_run(out)
        lines = summary(runs) + (against(runs, others, str(args.against)) if others else [])
    except DriveILError as e:
        print(e, file=sys.stderr)
        return 2
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
