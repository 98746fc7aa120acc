"""How much a student's collision rate owes to its network seed, and what an ensemble of retrained networks does.

Retrains a run's final DAgger student on exactly its aggregate (the demonstrations it trained on and every
round log, :func:`~drive_il.learning.dagger.aggregate`) once per network seed (``student.seed``, every other
setting the scenario's and ``--set``'s), then drives the run's own final student, each retrained one and each
ensemble of them (``--ensembles``: the networks of those seeds as one ``student.ensemble``, the same
networks ``student.ensemble: K`` trains from the first seed on) on the same seeds, each paired with the
run's own student. ``--pool`` adds other runs' round logs (the same scenario's) to the aggregate: what more
labels would do. ``--baseline DIR`` (an earlier ``--out`` with the same seeds, say without a ``--set``) drives its
``seed_K`` students too and pairs each retrained network with the baseline's of the same seed, then all of them
at once (``--records`` keeps this retraining's policies only): one exact McNemar over every (network seed, episode seed) pair, which is what ranks two settings
when one retraining moves the count by more than the settings do. Validation seeds for anything tuned on.
Each retrained student is ``student.ensemble`` networks; with ``student.final_ensemble`` K the run's own final
student is K networks, the retrained seeds ``seed`` to ``seed + K - 1`` as one ``--ensembles`` group.

With ``--final`` each retrained student is the job's final student instead: ``student.for_final()``, the
``final_ensemble`` networks from that network seed on, vetoing as the final students do; the run's own
``student.seed`` then retrains its final student bit for bit (a check that the data and settings are the job's), and
``--set`` or ``--pool`` show what a change does to the student the target is measured on. ``--all-demos``
trains on BC's demonstrations at its largest budget as well as DAgger's (round 0's are among them): more labels
from the expert's own state distribution, at no expert time the job has not already spent.

    python benchmarks/retrain_seeds.py logs/demo --scenario scenarios/highway.yaml --seeds 0,1,2 \\
        --ensembles "0,1,2" --start 200300 --episodes 300 --out logs/retrain
    python benchmarks/retrain_seeds.py logs/demo --scenario scenarios/highway.yaml --seeds 0 --final \\
        --pool logs/demo-seed1 --start 202600 --episodes 600 --out logs/retrain-pooled
"""

from __future__ import annotations

import os
import sys

sys.path[:] = [  # benchmarks/logging.py would shadow the standard library's logging
    p for p in sys.path if os.path.abspath(p or os.curdir) != os.path.dirname(os.path.abspath(__file__))
]

import argparse
import dataclasses
import json
from functools import partial
from pathlib import Path

from pydantic import ValidationError

from drive_il.cli.options import seed_list
from drive_il.config import Scenario, did_you_mean
from drive_il.config_student import FINAL_OVERRIDES
from drive_il.evaluation.paired import compare_collisions, compare_pooled
from drive_il.evaluation.side_by_side import Driven, side_by_side
from drive_il.learning.bc import train_student
from drive_il.learning.dagger import aggregate, round_logs
from drive_il.learning.sensor_draws import with_sensor_draws
from drive_il.learning.students import Student
from drive_il.policies.base import Policy
from drive_il.recording.dataset import Dataset, SensorDraw
from drive_il.rollout.executors import InProcess, ProcessPool
from drive_il.rollout.heartbeat import to_stderr
from drive_il.scenarios import load_scenario


def _last_numbered(run: Path, prefix: str, missing: str) -> Path:
    """``run``'s ``{prefix}_N`` folder with the largest N; a one-line exit (``missing``) when it has none."""
    folders = [p for p in run.glob(f"{prefix}_*") if p.name.split("_")[1].isdigit()]
    if not folders:
        print(f"{run}: no {prefix}_N folder: {missing}", file=sys.stderr)
        raise SystemExit(2)
    return max(folders, key=lambda p: int(p.name.split("_")[1]))


def final_policy(run: Path) -> Path:
    """``run``'s last DAgger student (``policy_K`` with the largest K)."""
    return _last_numbered(run, "policy", "not a drive-il run or dagger folder")


def largest_bc(run: Path) -> Path:
    """``run``'s BC student at its largest label budget (``bc_N`` with the largest N)."""
    return _last_numbered(run, "bc", "--all-demos needs a main job's run folder")


def _card_seeds(folder: Path) -> set[int]:
    return set(json.loads((folder / "card.json").read_text())["training"]["seeds"])


def final_aggregate(
    run: Path,
    scenario: Scenario,
    pool: list[Path],
    *,
    all_demos: bool = False,
    sensor_draw: SensorDraw | None = None,
) -> Dataset:
    """The data ``run``'s last student trained on (its card names the demonstrations' seeds), plus the round
    logs of the ``pool`` runs; with ``all_demos``, BC's demonstrations at its largest budget as well (not the
    held-out episodes the job keeps for the realizability gap). ``sensor_draw``: the same rows through that
    draw of the sensor, as the job trains with ``student.sensor_draws``."""
    demo_seeds = _card_seeds(final_policy(run)) | (_card_seeds(largest_bc(run)) if all_demos else set())

    def part(folder: Path, seeds: set[int]) -> Dataset:
        demos = sorted(folder.glob("demos_part*.mcap"))
        return aggregate(
            demos, round_logs(folder), scenario, scenario.dagger.label, seeds, sensor_draw=sensor_draw
        )

    # the pooled runs' demonstrations once, the run's own: set() keeps none of theirs
    return Dataset.concatenate([part(run, demo_seeds), *(part(other, set()) for other in pool)])


def _student(folders: tuple[str, ...], scenario: Scenario) -> Policy:
    """The student of ``folders[0]``, with the networks of every folder as its members."""
    students = [Student.load(f, scenario=scenario) for f in folders]
    if len(students) == 1:
        return students[0]
    members = tuple(m for s in students for m in s.members)
    return dataclasses.replace(students[0], members=members, name="+".join(Path(f).name for f in folders))


def pair_with_baseline(driven: dict[str, Driven], seeds: list[int], baseline: Path, out: Path) -> None:
    """Print each ``out/seed_K`` paired with ``baseline/seed_K``, then pooled over every network seed."""
    new = {s: driven[str(out / f"seed_{s}")] for s in seeds}
    old = {s: driven[str(baseline / f"seed_{s}")] for s in seeds}
    for seed in seeds:
        c = compare_collisions("new", "baseline", new[seed].collided, old[seed].collided)
        print(f"seed {seed}: {sum(new[seed].collided.values())} vs the baseline's {sum(old[seed].collided.values())}; "
              f"only this {c.only_a}, only the baseline {c.only_b}, McNemar p = {c.p_value:.3f}")  # fmt: skip
    c = compare_pooled(
        "new", "baseline", {s: d.collided for s, d in new.items()}, {s: d.collided for s, d in old.items()}
    )
    speed, speed_old = (sum(d.mean_speed_mps for d in x.values()) / len(seeds) for x in (new, old))
    print(f"pooled over {len(seeds)} network seeds, n = {c.n}: {round(c.value_a * c.n)} vs "
          f"{round(c.value_b * c.n)} collisions, mean speed {speed:.2f} vs {speed_old:.2f} m/s; only this "
          f"{c.only_a}, only the baseline {c.only_b}, McNemar p = {c.p_value:.4f}")  # fmt: skip


def parse_settings(items: list[str], scenario: Scenario, *, final: bool) -> dict[str, str]:
    """``--set FIELD=VALUE ...`` as a dict, checked against the scenario's student settings.

    With ``final``, a field that ``for_final()`` would replace by a ``final_*`` value the scenario sets is
    refused: the retrained student would silently not have it.
    """
    settings = {}
    for item in items:
        field, sep, value = item.partition("=")
        if not sep:
            raise ValueError(f"{item!r}: expected FIELD=VALUE, e.g. decisive_weight=5")
        settings[field] = value
    try:
        type(scenario.student).model_validate({**scenario.student.model_dump(), **settings})
    except ValidationError as e:
        error = e.errors()[0]
        field = ".".join(map(str, error["loc"]))
        if error["type"] == "extra_forbidden":  # the scenario file's wording, "did you mean" included
            raise ValueError(
                f"{field}: unknown key{did_you_mean(field, list(type(scenario.student).model_fields))}"
            ) from None
        raise ValueError(f"{field}: {error['msg']}") from None
    for field in settings:
        replaced = FINAL_OVERRIDES.get(field)
        if final and replaced and getattr(scenario.student, replaced) is not None:
            raise ValueError(f"{field}: --final uses {replaced} instead (the scenario sets it); set that")
    return settings


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path, help="a drive-il run folder (demos_part*.mcap, round_*.mcap, policy_*)")
    ap.add_argument("--scenario", required=True, help="the scenario the run drove")
    ap.add_argument(
        "--seeds", type=seed_list, required=True, help="network seeds to retrain with, comma-separated"
    )
    ap.add_argument(
        "--ensembles", default="", help='"0,1,2;3,4,5": ensembles of retrained seeds to drive too'
    )
    ap.add_argument(
        "--pool", type=Path, nargs="*", default=[], help="other runs whose round logs join the data"
    )
    ap.add_argument(
        "--set", nargs="*", default=[], metavar="FIELD=VALUE", help="student settings, e.g. features=raw"
    )
    ap.add_argument(
        "--final",
        action="store_true",
        help="retrain the job's final student (final_ensemble networks from each seed, the final veto)",
    )
    ap.add_argument(
        "--all-demos",
        action="store_true",
        help="train on BC's demonstrations at its largest budget as well (the same files, more episodes)",
    )
    ap.add_argument(
        "--baseline", type=Path, help="an earlier --out with the same seeds: pair each network with its own"
    )
    ap.add_argument(
        "--records", type=Path, help="write every policy's per-seed collisions and mean speed here (JSON)"
    )
    ap.add_argument("--start", type=int, required=True, help="first seed driven (validation: 200000+)")
    ap.add_argument("--episodes", type=int, default=300)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, required=True, help="where the retrained students go")
    args = ap.parse_args()
    network_seeds = args.seeds
    if args.baseline and not all((args.baseline / f"seed_{s}").is_dir() for s in network_seeds):
        print(f"--baseline {args.baseline}: no seed_K folder for every one of --seeds", file=sys.stderr)
        return 2
    if args.baseline and args.baseline.resolve() == args.out.resolve():
        print(
            f"--baseline {args.baseline}: the same folder as --out, whose students this retrains",
            file=sys.stderr,
        )
        return 2
    if args.final and args.ensembles:
        print(
            "--ensembles with --final: each retrained final student is already its ensemble", file=sys.stderr
        )
        return 2
    if args.records and not args.records.parent.is_dir():
        print(f"--records {args.records}: no folder {args.records.parent}", file=sys.stderr)
        return 2
    scenario = load_scenario(args.scenario)
    try:
        settings = parse_settings(args.set, scenario, final=args.final)
    except ValueError as e:
        print(f"--set: {e}", file=sys.stderr)
        return 2
    data = final_aggregate(args.run, scenario, args.pool, all_demos=args.all_demos)
    print(
        f"{len(data)} labelled states from {args.run}"
        + (f" and {len(args.pool)} more runs" if args.pool else "")
    )
    students = {}
    for seed in network_seeds:
        student = type(scenario.student).model_validate(
            {**scenario.student.model_dump(), **settings, "seed": seed}
        )
        students[seed] = student.for_final() if args.final else student
    # the sensor's draws of the same rows: one set for every network seed (the seed does not change them)
    seen = with_sensor_draws(
        data,
        partial(final_aggregate, args.run, scenario, args.pool, all_demos=args.all_demos),
        scenario.model_copy(update={"student": students[network_seeds[0]]}),
    )
    for seed, student in students.items():
        result = train_student(
            seen, scenario=scenario.model_copy(update={"student": student}), name=f"seed_{seed}"
        )
        result.save(args.out / f"seed_{seed}")
        print(
            f"seed {seed}: best epoch {result.best_epoch}, validation agreement {result.val_agreement:.4f}",
            flush=True,
        )
    groups = [(str(final_policy(args.run)),)] + [(str(args.out / f"seed_{s}"),) for s in network_seeds]
    groups += [
        tuple(str(args.out / f"seed_{s}") for s in g.split(",")) for g in args.ensembles.split(";") if g
    ]
    if args.baseline:
        groups += [(str(args.baseline / f"seed_{s}"),) for s in network_seeds]
    policies = [
        ("+".join(Path(f).name for f in g) if len(g) > 1 else g[0], partial(_student, g)) for g in groups
    ]
    seeds = list(range(args.start, args.start + args.episodes))
    driven = {}
    with ProcessPool(workers=args.workers) if args.workers > 1 else InProcess() as executor:
        for result in side_by_side(scenario, policies, seeds, executor=executor, on_event=to_stderr):
            print(result.line, flush=True)
            driven[result.name] = result
    if args.records:  # this retraining's policies only: one retraining per file (pool_retrains.py)
        baseline = {str(args.baseline / f"seed_{s}") for s in network_seeds} if args.baseline else set()
        args.records.write_text(json.dumps({
            name: {"collided": {str(s): c for s, c in d.collided.items()}, "mean_speed_mps": d.mean_speed_mps}
            for name, d in driven.items() if name not in baseline
        }, indent=1))  # fmt: skip
    if args.baseline:
        pair_with_baseline(driven, network_seeds, args.baseline, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
