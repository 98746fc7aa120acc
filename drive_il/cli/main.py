"""``drive-il``: the scenario runner.

User errors (every :class:`~drive_il.errors.DriveILError`) print one line per
problem on stderr and exit with code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from drive_il import __version__
from drive_il.cli import theory
from drive_il.cli.options import add_executor_options, add_output_options, claim_output, executor_of
from drive_il.errors import ConfigError, DriveILError, OutputError, Problem
from drive_il.jobs import files
from drive_il.jobs.folder import claimed_file, claimed_folder

EXIT_USER_ERROR = 2

# Piped output (CI logs, files) gets wide tables instead of rich's 80-column default.
_out = Console(width=None if sys.stdout.isatty() else 200, soft_wrap=True)
_err = Console(stderr=True)


def _cmd_scenarios_list(args: argparse.Namespace) -> int:
    from drive_il.config import parse_scenario
    from drive_il.scenarios import shipped_scenarios

    for name, path in shipped_scenarios().items():
        try:
            description = parse_scenario(path.read_text(), source=str(path)).description
        except ConfigError as exc:
            description = f"[invalid: {exc.problems[0].message}]"
        print(f"{name:<22} {description}")
    return 0


def _cmd_scenarios_check(args: argparse.Namespace) -> int:
    from drive_il.scenarios import load_scenario

    failed = False
    for file in args.files:
        try:
            scenario = load_scenario(file)
        except ConfigError as exc:
            for problem in exc.problems:
                print(problem, file=sys.stderr)
            failed = True
        else:
            world = scenario.road.env_id if scenario.road is not None else Path(scenario.sumo.network).name
            print(f"{file}: ok ({scenario.name}, {scenario.backend.value}, {world})")
    return EXIT_USER_ERROR if failed else 0


def _seeds(scenario, episodes: int, seed: int | None) -> list[int]:
    if episodes < 1:
        raise ConfigError([Problem("--episodes", "", f"must be at least 1, got {episodes}")])
    if seed is not None and seed < 0:
        raise ConfigError([Problem("--seed", "", f"must be at least 0, got {seed}")])
    if seed is None:
        return scenario.seeds.eval.seeds(episodes) if episodes <= scenario.seeds.eval.count else []
    return list(range(seed, seed + episodes))


def _cmd_eval(args: argparse.Namespace) -> int:
    from drive_il.evaluation.metrics import summarize
    from drive_il.evaluation.report import summary_table
    from drive_il.policies.registry import policy_factory
    from drive_il.rollout.runner import run_episodes
    from drive_il.scenarios import load_scenario

    scenario = load_scenario(args.scenario)
    factory = policy_factory(args.policy)
    seeds = _seeds(scenario, args.episodes, args.seed)
    if not seeds:
        raise ConfigError(
            [Problem("--episodes", "", f"{scenario.name} has {scenario.seeds.eval.count} evaluation seeds")]
        )
    with executor_of(args) as executor, _progress() as progress:
        task = progress.add_task(f"{scenario.name} / {args.policy}", total=len(seeds))
        records = run_episodes(
            scenario, factory, seeds, executor=executor, on_episode=lambda r: progress.advance(task)
        )
    summary = summarize(records)
    _out.print(summary_table([summary]))
    if args.json:
        out = Path(args.json)
        payload = summary.to_json() | {"seeds": seeds, "drive_il_version": __version__}
        files.write_json(out, payload, indent=2)
        _out.print(f"wrote {out}")
    return 0


def _cmd_collect(args: argparse.Namespace) -> int:
    from drive_il.policies.registry import policy_factory
    from drive_il.rollout.collection import record_episodes
    from drive_il.scenarios import load_scenario

    scenario = load_scenario(args.scenario)
    factory = policy_factory(args.policy)
    if args.episodes < 1:
        raise ConfigError([Problem("--episodes", "", f"must be at least 1, got {args.episodes}")])
    if args.seed is not None and args.seed < 0:
        raise ConfigError([Problem("--seed", "", f"must be at least 0, got {args.seed}")])
    seeds = (
        list(range(args.seed, args.seed + args.episodes))
        if args.seed is not None
        else scenario.seeds.train.seeds(args.episodes)
    )
    out = Path(args.out)
    parts = sorted(out.parent.glob(f"{out.stem}_part*.mcap")) if out.parent.is_dir() else []
    if parts and not args.force:
        raise OutputError(f"{parts[0]}: exists (a part of an earlier --out {out}); --force replaces it")
    with claimed_file(out, force=args.force), executor_of(args) as executor, _progress() as progress:
        task = progress.add_task(f"{scenario.name} / {args.policy} -> {args.out}", total=len(seeds))
        chunks = record_episodes(
            scenario, factory, seeds, Path(args.out), executor=executor, scene=not args.no_scene,
            whole=True, on_episode=lambda r: progress.advance(task),
        )  # fmt: skip
    collisions = sum(r.collided for c in chunks for r in c.records)
    print(f"wrote {', '.join(str(c.path) for c in chunks)}: {len(seeds)} episodes, {collisions} collisions")
    return 0


def _cmd_logs_info(args: argparse.Namespace) -> int:
    from drive_il.recording.reader import info

    for file in args.files:
        report = info(file)
        print(f"{report['file']}")
        print(
            f"  scenario     {report['scenario']} ({report['scenario_hash']}), {report['backend']}, sensor {report['sensor']}"
        )
        print(
            f"  episodes     {report['episodes']} complete of {report['episodes_started']} started, {report['steps']} steps, {report['collisions']} collisions"
        )
        print(
            f"  policies     {', '.join(f'{k} x{v}' for k, v in report['policies'].items())}; rounds {report['rounds']}"
        )
        print(
            f"  size         {report['size_bytes'] / 1e6:.2f} MB, compression {report['compression_ratio']:.1f}x, {'indexed' if report['complete'] else 'no summary (run was interrupted)'}"
        )
        print(
            f"  written by   drive-il {report['drive_il']}, log schema v{report['schema_version']}: {report['command']}"
        )
        print("  topics")
        for topic, count in report["topics"].items():
            print(f"    {topic:<28} {count}")
    return 0


def _cmd_logs_recover(args: argparse.Namespace) -> int:
    from drive_il.recording.reader import recover

    with claimed_file(args.out, force=args.force):
        report = recover(args.file, args.out)
    damage = []
    if report.truncated:
        damage.append("the file was cut off")
    if report.bad_chunks:
        damage.append(f"{report.bad_chunks} corrupt chunk(s) skipped")
    print(
        f"wrote {args.out}: kept {report.episodes_kept} complete episodes, "
        f"lost {report.episodes_lost} unfinished or damaged" + (f" ({'; '.join(damage)})" if damage else "")
    )
    return 0


def _cmd_replay(args: argparse.Namespace) -> int:
    from drive_il.config import Engine
    from drive_il.recording.replay import replay

    engine = Engine(args.engine) if args.engine else None
    result = replay(args.file, episode=args.episode, verify=args.verify, video=args.video, engine=engine)
    if result.divergence is not None:
        step, field = result.divergence
        print(
            f"{args.file}: episode {result.episode} (seed {result.seed}) diverges at step {step}: {field}",
            file=sys.stderr,
        )
        return 1
    verdict = ", identical to the log at every step" if args.verify else ""
    print(f"replayed episode {result.episode} (seed {result.seed}): {result.steps} steps{verdict}")
    if result.video is not None:
        print(f"wrote {result.video}")
    return 0


def _cmd_train_bc(args: argparse.Namespace) -> int:
    from drive_il.learning.bc import train_student
    from drive_il.recording.dataset import load_dataset
    from drive_il.recording.replay import scenario_of
    from drive_il.scenarios import load_scenario

    scenario = load_scenario(args.scenario) if args.scenario else scenario_of(Path(args.logs[0]))
    data = load_dataset(args.logs, world_hash=scenario.world_hash())
    with _progress() as progress:
        task = progress.add_task("BC", total=scenario.student.epochs)

        def on_epoch(epoch: int, stats: dict[str, float]) -> None:
            progress.update(
                task,
                advance=1,
                description=f"BC loss {stats['train_loss']:.3f}/{stats['val_loss']:.3f} "
                f"agreement {stats['train_agreement']:.1%}/{stats['val_agreement']:.1%} (train/val)"
                + (
                    f", safety head {stats['val_safety_accuracy']:.1%}"
                    if "val_safety_accuracy" in stats
                    else ""
                ),
            )

        with claimed_folder(args.out, force=args.force):
            result = train_student(data, scenario=scenario, name=Path(args.out).name, on_epoch=on_epoch)
            result.save(args.out)
    print(
        f"wrote {args.out}: {len(data)} labels from {len(data.episodes)} episodes, best epoch {result.best_epoch}, "
        f"validation loss {result.val_loss:.3f}, agreement {result.val_agreement:.1%}"
    )
    return 0


def _cmd_dagger(args: argparse.Namespace) -> int:
    from pydantic import ValidationError

    from drive_il.config import DAggerConfig
    from drive_il.learning.dagger import run_dagger
    from drive_il.scenarios import load_scenario

    scenario = load_scenario(args.scenario)
    updates = {
        k: v
        for k, v in (("rounds", args.rounds), ("episodes_per_round", args.episodes_per_round))
        if v is not None
    }
    try:
        dagger = DAggerConfig.model_validate(scenario.dagger.model_dump() | updates)
    except ValidationError as exc:
        first = exc.errors()[0]
        option = "--" + str(first["loc"][0]).replace("_", "-")
        raise ConfigError([Problem(option, "", first["msg"])]) from None
    scenario = scenario.model_copy(update={"dagger": dagger})
    theory.check_learner(args)
    settings = f"{scenario.content_hash()} demos={sorted(str(Path(p).resolve()) for p in args.demos)}"
    with (
        claim_output(args, kind=f"dagger-{args.learner}", scenario_hash=settings) as job,
        executor_of(args) as executor,
    ):
        if args.learner != "ftl":
            return theory.run_learner(args, scenario, executor, job)
        run_dagger(
            scenario, out_dir=Path(args.out), demos=[Path(p) for p in args.demos], executor=executor,
            on_event=print, job=job,
        )  # fmt: skip
    print(f"wrote {args.out}: policy_K/, round_K_part*.mcap, rounds.json")
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    from drive_il.learning.pipeline import run_job
    from drive_il.scenarios import load_scenario

    scenario = load_scenario(args.scenario)
    with executor_of(args) as executor:
        run_job(
            scenario, Path(args.out), executor=executor, on_event=lambda m: print(m, flush=True),
            resume=args.resume, force=args.force,
        )  # fmt: skip
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    from drive_il.evaluation.run_report import write_report

    paths = write_report(Path(args.run_dir))
    print(f"wrote {paths.html}, {paths.metrics_json}, {paths.summary_md}")
    return 0


def _progress() -> Progress:
    return Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        console=_err,
        transient=True,
    )


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="drive-il", description="Imitation learning for driving: scenarios, experts, students, reports."
    )
    parser.add_argument("--version", action="version", version=f"drive-il {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    scenarios = commands.add_parser("scenarios", help="list and validate scenario files")
    scenario_commands = scenarios.add_subparsers(dest="scenarios_command", required=True, metavar="ACTION")
    listing = scenario_commands.add_parser("list", help="the shipped scenarios")
    listing.set_defaults(run=_cmd_scenarios_list)
    check = scenario_commands.add_parser(
        "check", help="validate files or shipped scenarios; one line per problem, exit 2 if any"
    )
    check.add_argument("files", nargs="+", metavar="SCENARIO")
    check.set_defaults(run=_cmd_scenarios_check)

    evaluate = commands.add_parser("eval", help="drive a policy on a scenario and print its metrics")
    evaluate.add_argument("scenario", metavar="SCENARIO", help="a scenario file or a shipped name")
    evaluate.add_argument(
        "--policy", required=True, help="autopilot (more arrive with the expert and learners)"
    )
    evaluate.add_argument("--episodes", type=int, default=20, help="episodes to run (default 20)")
    evaluate.add_argument(
        "--seed", type=int, default=None, help="first seed; default: the scenario's evaluation seeds"
    )
    add_executor_options(evaluate, workers=1)
    evaluate.add_argument("--json", metavar="OUT", help="also write the metrics as JSON")
    evaluate.set_defaults(run=_cmd_eval)

    collect = commands.add_parser("collect", help="drive episodes and record them, expert-labelled, to MCAP")
    collect.add_argument("scenario", metavar="SCENARIO")
    collect.add_argument("--policy", default="expert", help="who drives (default: expert)")
    collect.add_argument("--episodes", type=int, default=10)
    collect.add_argument(
        "--seed", type=int, default=None, help="first seed; default: the scenario's train seeds"
    )
    collect.add_argument("--out", required=True, metavar="FILE.mcap")
    collect.add_argument("--force", action="store_true", help="replace an existing --out log")
    collect.add_argument(
        "--no-scene", action="store_true", help="skip the /foxglove/scene topic (smaller logs)"
    )
    add_executor_options(collect, workers=1)
    collect.set_defaults(run=_cmd_collect)

    logs = commands.add_parser("logs", help="inspect and repair MCAP logs")
    log_commands = logs.add_subparsers(dest="logs_command", required=True, metavar="ACTION")
    log_info = log_commands.add_parser("info", help="episodes, steps, topics, policies, size")
    log_info.add_argument("files", nargs="+", metavar="FILE")
    log_info.set_defaults(run=_cmd_logs_info)
    log_recover = log_commands.add_parser(
        "recover", help="write a valid indexed copy with every intact episode"
    )
    log_recover.add_argument("file", metavar="FILE")
    log_recover.add_argument("--out", required=True, metavar="FIXED.mcap")
    log_recover.add_argument("--force", action="store_true", help="replace an existing --out log")
    log_recover.set_defaults(run=_cmd_logs_recover)

    replay = commands.add_parser("replay", help="re-simulate a logged episode (and check it, or film it)")
    replay.add_argument("file", metavar="FILE")
    replay.add_argument("--episode", type=int, default=0)
    replay.add_argument(
        "--verify", action="store_true", help="exit 1 at the first step that differs from the log"
    )
    replay.add_argument("--video", metavar="OUT", help="render the episode to a .gif or .mp4")
    replay.add_argument(
        "--engine",
        choices=["fast", "stock"],
        help="re-simulate a highway-env log on this engine (stock: check a fast-engine log against highway-env)",
    )
    replay.set_defaults(run=_cmd_replay)

    train = commands.add_parser("train", help="train a student from logs")
    train_commands = train.add_subparsers(dest="train_command", required=True, metavar="LEARNER")
    bc = train_commands.add_parser("bc", help="behaviour cloning: maximum likelihood on the expert's labels")
    bc.add_argument("logs", nargs="+", metavar="LOG")
    bc.add_argument("--out", required=True, metavar="DIR")
    bc.add_argument("--force", action="store_true", help="replace an existing student folder")
    bc.add_argument("--scenario", help="scenario for the student settings (default: the first log's)")
    bc.set_defaults(run=_cmd_train_bc)

    dagger = commands.add_parser("dagger", help="DAgger with expert takeover from expert demonstrations")
    dagger.add_argument("scenario", metavar="SCENARIO")
    dagger.add_argument(
        "--demos",
        required=True,
        nargs="+",
        metavar="LOG",
        help="round-0 expert demonstrations (drive-il collect)",
    )
    dagger.add_argument("--rounds", type=int, default=None)
    dagger.add_argument("--episodes-per-round", type=int, default=None)
    dagger.add_argument("--out", required=True, metavar="RUN_DIR")
    add_output_options(dagger)
    theory.add_dagger_options(dagger)
    add_executor_options(dagger, workers=2)
    dagger.set_defaults(run=_cmd_dagger)

    run = commands.add_parser("run", help="the main job: demonstrations, BC, DAgger, evaluation, report")
    run.add_argument("scenario", metavar="SCENARIO")
    run.add_argument("--out", required=True, metavar="RUN_DIR")
    add_output_options(run)
    add_executor_options(run, workers=2)
    run.set_defaults(run=_cmd_run)

    report = commands.add_parser("report", help="(re)write report.html, metrics.json, summary.md of a run")
    report.add_argument("run_dir", metavar="RUN_DIR")
    report.set_defaults(run=_cmd_report)
    theory.add_commands(commands)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except DriveILError as exc:
        for line in str(exc).splitlines():
            print(line, file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into `head` and closed: not an error
        sys.stderr = open(os.devnull, "w")  # noqa: SIM115
        return 0


if __name__ == "__main__":
    sys.exit(main())
