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

``--more START:COUNT`` drives each run's final DAgger student on COUNT more seeds from START as well (and,
with ``--against``, the other setting's, in this scenario's world), and pairs over them too; the expert
drives them once, for the speed the students' is a share of. Everything it drives is kept in
``OUT/more/START_COUNT/``, named by a hash of the world and of the student's files, so that a second call
reads back what the same student drove in the same world, and nothing else. Why: a report's 200 episodes
per run cannot tell two settings a few crashes in 600 apart, and the job's evaluation seeds cannot grow
without the runs being made again.
They must be validation seeds beyond the report's: neither the training seeds nor the ones it drove.

    python benchmarks/job_seeds.py logs/variant.yaml --seeds 0,1,2 --out logs/variant --against logs/job-seeds \
        --more 203400:600 --resume
"""

from __future__ import annotations

import os
import sys

sys.path[:] = [  # benchmarks/logging.py would shadow the standard library's logging
    p for p in sys.path if os.path.abspath(p or os.curdir) != os.path.dirname(os.path.abspath(__file__))
]

import argparse
import hashlib
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydantic import ValidationError

from drive_il.cli.options import parse_seed_list
from drive_il.config import Scenario
from drive_il.config_seeds import SeedRange
from drive_il.errors import DriveILError
from drive_il.evaluation.metrics import wilson_interval
from drive_il.evaluation.paired import compare_collisions, compare_means, compare_pooled
from drive_il.evaluation.run_folder import PolicyResult, Run, load_evaluation, load_run
from drive_il.learning.pipeline import Evaluated, evaluate, run_job
from drive_il.learning.students import student_factory
from drive_il.policies.registry import policy_factory
from drive_il.rollout.executors import Executor, InProcess, ProcessPool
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


def more_summary(
    more: Mapping[int, PolicyResult], expert: PolicyResult, block: SeedRange, where: str = ""
) -> list[str]:
    """Each run's final DAgger student on ``--more``'s seeds, then pooled, beside the expert on them.

    ``where``: the other setting's folder, whose lines then name it (``against DIR/seed_K, seeds ...``).
    """
    span = f"{block.start}-{block.stop - 1}"
    speed = expert.summary.mean_speed_mps
    lines = [] if where else [f"seeds {span}: expert {_rate(*_of([expert]), None)}"]
    for seed, result in more.items():
        name = f"against {where}/seed_{seed}" if where else f"network seed {seed}"
        lines.append(f"{name}, seeds {span}: DAgger {_rate(*_of([result]), speed)}")
    pooled = f"against {where}, pooled" if where else "pooled"
    lines.append(f"{pooled}, seeds {span}: DAgger {_rate(*_of(list(more.values())), speed)}")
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


@dataclass(frozen=True)
class Driven:
    """A final DAgger student's episodes driven to an end, by episode seed: the report's, and ``--more``'s."""

    collided: dict[int, bool]
    speed_mps: dict[int, float]
    """Each episode's mean speed [m/s]."""

    @classmethod
    def of(cls, *results: PolicyResult) -> Driven:
        """The episodes of every evaluation given, which must not share a seed (one episode per seed)."""
        collided, speed = {}, {}
        for result in results:
            if collided.keys() & result.collided_by_seed.keys():
                raise DriveILError(
                    f"{result.name}: an episode seed driven twice (--more overlaps the report's)"
                )
            collided |= result.collided_by_seed
            speed |= result.speed_by_seed()
        return cls(collided, speed)


def more_block(text: str) -> SeedRange:
    """``START:COUNT`` as a seed range; a ValueError that quotes ``text`` if not."""
    start, colon, count = text.partition(":")
    try:
        if not colon:
            raise ValueError
        values = int(start), int(count)
    except ValueError:
        raise ValueError(f"--more {text!r}: expected START:COUNT, two integers") from None
    try:
        return SeedRange(start=values[0], count=values[1])
    except ValidationError as e:
        reason = e.errors()[0]
        raise ValueError(
            f"--more {text!r}: {reason['loc'][0] if reason['loc'] else 'range'}: {reason['msg']}"
        ) from None


def check_more(block: SeedRange, scenario: Scenario) -> None:
    """Refuse ``--more`` seeds that training drew from, or that the report drove already (counted twice).

    Evaluation seeds beyond the report's are not refused: a copy of a scenario for tuning moves its
    ``seeds.eval`` to validation seeds, and this script cannot tell such a copy from a final measurement.
    """
    report = SeedRange(start=scenario.seeds.eval.start, count=scenario.dagger.final_episodes)
    for name, taken in (("the training seeds", scenario.seeds.train), ("the report's seeds", report)):
        if block.overlaps(taken):
            raise DriveILError(f"--more {block.start}:{block.count}: overlaps {name} {taken}")


def check_same_report(runs: Mapping[int, Run], others: Mapping[int, Run], where: str) -> None:
    """Refuse pairing runs whose reports drove other seeds: ``--more`` would hide it, pairing only its own."""
    for seed, run in runs.items():
        if set(run.dagger.collided_by_seed) != set(others[seed].dagger.collided_by_seed):
            raise DriveILError(f"--against {where}: seed_{seed}'s report drove other episode seeds than this "
                               "one's (give both scenarios the same seeds.eval)")  # fmt: skip


def folder_digest(folder: Path) -> str:
    """sha256 of every file in a student folder (its card and weights): which student drove."""
    digest = hashlib.sha256()
    for file in sorted(f for f in folder.iterdir() if f.is_file()):
        digest.update(file.name.encode() + b"\0" + file.read_bytes())
    return digest.hexdigest()


@dataclass(frozen=True)
class Driver:
    """A policy ``--more`` drives: as the job evaluates it, what identifies it, and where it came from."""

    policy: Evaluated
    identity: str
    """Its files' digest (a student) or its settings (the expert): with the world, the cache key."""
    source: str
    """Its folder, or ``expert``: what the progress lines name."""


def final_student(run_dir: Path, run: Run) -> Driver:
    """The run's final DAgger student as the job evaluates it, identified by its folder's digest."""
    number, labels, result = run.dagger_rounds()[-1]
    folder = run_dir / f"policy_{number}"
    return Driver(Evaluated(result.name, student_factory(folder), labels, result.networks), folder_digest(folder),
                  str(folder))  # fmt: skip


def the_expert(scenario: Scenario) -> Driver:
    """The expert, identified by what it plans with (the world hash keys the rest)."""
    settings = json.dumps(scenario.model_dump(mode="json", include={"expert", "cost"}), sort_keys=True)
    return Driver(Evaluated("expert", policy_factory("expert")), settings, "expert")


def more_path(out: Path, block: SeedRange, scenario: Scenario, name: str, identity: str) -> Path:
    """Where ``--more`` keeps a policy's episodes on ``block``: under ``out``, by the world and the policy.

    Keyed by content, not by name: a file another student or another world drove is never read back.
    """
    key = hashlib.sha256(f"{scenario.world_hash()}\n{identity}".encode()).hexdigest()[:16]
    return out / "more" / f"{block.start}_{block.count}" / f"{name}-{key}.json"


def drive_more(
    out: Path, block: SeedRange, scenario: Scenario, executor: Executor, driver: Driver
) -> PolicyResult:
    """``driver``'s policy on ``block`` in this scenario's world, read back from :func:`more_path` if driven already.

    Driving says so, with a heartbeat every 30 s: a block of 600 seeds takes a minute or more per policy.
    """
    policy = driver.policy
    path = more_path(out, block, scenario, policy.name, driver.identity)
    if not path.is_file():
        print(f"--more: {driver.source} on {block.count} seeds from {block.start}, into {path}", flush=True)
        evaluate(scenario, policy.factory, path.stem, policy.labels, block.seeds(), path.parent, executor,
                 on_event=print, networks=policy.networks)  # fmt: skip
    return load_evaluation(path)


def drive_blocks(
    out: Path,
    block: SeedRange,
    scenario: Scenario,
    executor: Executor,
    runs: Mapping[int, Run],
    other_dir: Path | None,
    others: Mapping[int, Run] | None,
) -> tuple[PolicyResult, dict[int, PolicyResult], dict[int, PolicyResult]]:
    """The expert, each run's final DAgger student and each other run's on ``block``, in this world."""
    expert = drive_more(out, block, scenario, executor, the_expert(scenario))
    mine = {
        k: drive_more(out, block, scenario, executor, final_student(out / f"seed_{k}", r))
        for k, r in runs.items()
    }
    theirs = {}
    for k, run in (others or {}).items():
        theirs[k] = drive_more(out, block, scenario, executor, final_student(other_dir / f"seed_{k}", run))
    return expert, mine, theirs


def with_more(runs: Mapping[int, Run], more: Mapping[int, PolicyResult]) -> dict[int, Driven]:
    """Each run's final DAgger student's report episodes, and its ``--more`` episodes where driven."""
    return {k: Driven.of(r.dagger, *([more[k]] if k in more else [])) for k, r in runs.items()}


def against(this: Mapping[int, Driven], others: Mapping[int, Driven], where: str) -> list[str]:
    """Each run's final DAgger student against the other setting's of the same network seed, then pooled.

    Collisions by exact McNemar on the episode seeds both drove, mean speed by a paired bootstrap
    (``this - that``, seeded: the same runs print the same lines).
    """
    lines = []
    for seed, mine in this.items():
        theirs = others[seed]
        c = compare_collisions("this", "that", mine.collided, theirs.collided)
        if c.n == 0:
            raise DriveILError(f"--against {where}: seed_{seed}'s final students drove no episode seed in common "
                               "(give both scenarios the same seeds.eval)")  # fmt: skip
        s = compare_means("this", "that", "mean_speed_mps", mine.speed_mps, theirs.speed_mps,
                          rng=np.random.default_rng(seed))  # fmt: skip
        lines.append(
            f"against {where}/seed_{seed}, n = {c.n}: DAgger {round(c.value_a * c.n)} vs {round(c.value_b * c.n)} "
            f"collisions, only this crashed on {c.only_a}, only that on {c.only_b}, McNemar p = {c.p_value:.3f}; "
            f"speed {s.value_a:.2f} vs {s.value_b:.2f} m/s, {s.difference:+.2f} [{s.ci95[0]:+.2f}, {s.ci95[1]:+.2f}]"
        )
    c = compare_pooled("this", "that", {k: d.collided for k, d in this.items()},
                       {k: others[k].collided for k in this})  # fmt: skip
    s = compare_means(
        "this", "that", "mean_speed_mps",
        {(k, e): v for k, d in this.items() for e, v in d.speed_mps.items()},
        {(k, e): v for k in this for e, v in others[k].speed_mps.items()},
        rng=np.random.default_rng(0),
    )  # fmt: skip
    lines.append(
        f"against {where}, pooled over {len(this)} runs, n = {c.n}: DAgger {round(c.value_a * c.n)} vs "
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
    ap.add_argument("--more", metavar="START:COUNT",
                    help="also drive each final DAgger student (and --against's) on these validation seeds")  # fmt: skip
    args = ap.parse_args()
    try:
        seeds = parse_seed_list(args.seeds)
    except ValueError as e:
        print(f"--seeds {e}", file=sys.stderr)
        return 2
    try:
        block = more_block(args.more) if args.more else None
    except ValueError as e:
        print(e, file=sys.stderr)
        return 2
    try:
        scenario = load_scenario(args.scenario)
        if block is not None:
            check_more(block, scenario)
        others = load_against(args.against, seeds) if args.against else None
        runs = {}
        with ProcessPool(workers=args.workers) if args.workers > 1 else InProcess() as executor:
            for seed in seeds:
                student = scenario.student.model_copy(update={"seed": seed})
                out = args.out / f"seed_{seed}"
                run_job(scenario.model_copy(update={"student": student}), out, executor=executor,
                        resume=args.resume and out.exists())  # fmt: skip
                runs[seed] = load_run(out)
            if others is not None:
                check_same_report(runs, others, str(args.against))
            expert, more, more_others = (
                drive_blocks(args.out, block, scenario, executor, runs, args.against, others)
                if block is not None
                else (None, {}, {})
            )
        lines = summary(runs) + (more_summary(more, expert, block) if block else [])
        if others:
            if block is not None:
                lines += more_summary(more_others, expert, block, str(args.against))
            lines += against(with_more(runs, more), with_more(others, more_others), str(args.against))
    except DriveILError as e:
        print(e, file=sys.stderr)
        return 2
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
