"""``drive-il``: the scenario runner.

User errors (every :class:`~drive_il.errors.DriveILError`, and an OSError such as a full
disk or a folder it may not write, named by its path) print one line per problem on stderr
and exit with code 2, never a traceback. Anything else is a bug in drive-il: its traceback
goes to a file (``traceback-<time>.txt`` in the job's output folder, else ``logs/``) and
stderr gets one line that points to it, exit code 1.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
import traceback
from collections.abc import Sequence
from pathlib import Path

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from drive_il import __version__
from drive_il.cli import export, theory
from drive_il.cli.options import (
    add_executor_options,
    add_output_options,
    claim_output,
    executor_of,
    out_folder,
)
from drive_il.errors import ConfigError, DriveILError, OutputError, Problem
from drive_il.jobs import files
from drive_il.jobs.folder import claimed_file, claimed_folder

EXIT_USER_ERROR = 2
EXIT_BUG = 1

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
    from drive_il.seed_plan import main_job_plan, plan_problems

    failed = False
    for file in args.files:
        try:
            scenario = load_scenario(file)
            problems = plan_problems(
                main_job_plan(scenario.seeds, scenario.dagger), scenario.seeds, source=file
            )
            if problems:  # it loads, but `drive-il run` would refuse it: its budgets do not fit its seeds
                raise ConfigError(problems)
        except ConfigError as exc:
            for problem in exc.problems:
                print(problem, file=sys.stderr)
            failed = True
        else:
            world = scenario.road.env_id if scenario.road is not None else Path(scenario.sumo.network).name
            print(f"{file}: ok ({scenario.name}, {scenario.backend.value}, {world})")
    return EXIT_USER_ERROR if failed else 0


def _seeds(scenario, episodes: int, seed: int | None, *, default: str, purpose: str) -> list[int]:
    """``--seed`` onwards, or the first ``--episodes`` seeds of the scenario's ``default`` range."""
    from drive_il.config_seeds import MAX_SEED
    from drive_il.seed_plan import check_plan, first

    if episodes < 1:
        raise ConfigError([Problem("--episodes", "", f"must be at least 1, got {episodes}")])
    if seed is not None and seed < 0:
        raise ConfigError([Problem("--seed", "", f"must be at least 0, got {seed}")])
    if seed is not None and seed + episodes - 1 > MAX_SEED:
        raise ConfigError(
            [Problem("--seed", "", f"{seed} + {episodes} episodes runs past the largest seed {MAX_SEED}")]
        )
    if seed is not None:
        return list(range(seed, seed + episodes))
    use = first(scenario.seeds, default, episodes, purpose, "--episodes")
    check_plan([use], scenario.seeds, source=scenario.source)
    return list(use.seeds)


def _cmd_eval(args: argparse.Namespace) -> int:
    from drive_il.evaluation.metrics import episode_rows, summarize
    from drive_il.evaluation.report import summary_table
    from drive_il.policies.registry import policy_factory
    from drive_il.rollout.runner import run_episodes
    from drive_il.scenarios import load_scenario

    scenario = load_scenario(args.scenario)
    factory = policy_factory(args.policy)
    seeds = _seeds(scenario, args.episodes, args.seed, default="eval", purpose="evaluations")
    with executor_of(args) as executor, _progress() as progress:
        task = progress.add_task(f"{scenario.name} / {args.policy}", total=len(seeds))
        records = run_episodes(
            scenario, factory, seeds, executor=executor, on_episode=lambda r: progress.advance(task)
        )
    summary = summarize(records)
    _out.print(summary_table([summary]))
    if args.json:
        out = Path(args.json)
        payload = summary.to_json() | {"seeds": seeds, "drive_il_version": __version__,
                                       "per_episode": episode_rows(records)}  # fmt: skip
        files.write_json(out, payload, indent=2)
        _out.print(f"wrote {out}")
    return 0


def _cmd_collect(args: argparse.Namespace) -> int:
    from drive_il.evaluation.records import Outcome
    from drive_il.policies.registry import policy_factory
    from drive_il.recording.writer import existing_parts
    from drive_il.rollout.collection import record_episodes
    from drive_il.scenarios import load_scenario

    scenario = load_scenario(args.scenario)
    factory = policy_factory(args.policy)
    seeds = _seeds(scenario, args.episodes, args.seed, default="train", purpose="demonstrations")
    out = Path(args.out)
    parts = existing_parts(out)
    if parts and not args.force:
        raise OutputError(f"{parts[0]}: exists (a part of an earlier --out {out}); --force replaces it")
    with claimed_file(out, force=args.force), executor_of(args) as executor, _progress() as progress:
        task = progress.add_task(f"{scenario.name} / {args.policy} -> {args.out}", total=len(seeds))
        chunks = record_episodes(
            scenario, factory, seeds, Path(args.out), executor=executor, scene=not args.no_scene,
            whole=True, substeps=args.substeps, on_episode=lambda r: progress.advance(task),
        )  # fmt: skip
    records = [r for c in chunks for r in c.records]
    errors = [r for r in records if r.outcome is Outcome.ERROR]
    print(
        f"wrote {', '.join(str(c.path) for c in chunks)}: {len(seeds)} episodes, "
        f"{sum(r.collided for r in records)} collisions"
        + (
            f", {len(errors)} simulator errors (the first, seed {errors[0].seed}: {errors[0].error})"
            if errors
            else ""
        )
    )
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


SHOWN_PROBLEMS = 10
"""Problems ``logs check`` prints per file."""


def _cmd_logs_check(args: argparse.Namespace) -> int:
    from drive_il.recording.doctor import check_log

    failed = 0
    for name in args.files:
        path = Path(name)
        if not path.is_file():
            raise DriveILError(f"{name}: no such log")
        problems = check_log(path)
        failed += bool(problems)
        print(f"{name}: " + ("ok" if not problems else f"{len(problems)} problem(s)"))
        for problem in problems[:SHOWN_PROBLEMS]:
            print(f"  {problem}")
        if len(problems) > SHOWN_PROBLEMS:
            print(f"  ... and {len(problems) - SHOWN_PROBLEMS} more (the first usually causes the rest)")
    return 1 if failed else 0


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
    from functools import partial

    from drive_il.learning.bc import train_student
    from drive_il.learning.sensor_draws import with_sensor_draws
    from drive_il.recording.dataset import load_dataset
    from drive_il.recording.replay import scenario_of
    from drive_il.scenarios import load_scenario

    out = out_folder(args.out)
    scenario = load_scenario(args.scenario) if args.scenario else scenario_of(Path(args.logs[0]))
    data = load_dataset(args.logs, world_hash=scenario.world_hash())
    seen = with_sensor_draws(
        data, partial(load_dataset, args.logs, world_hash=scenario.world_hash()), scenario
    )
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

        with claimed_folder(out, force=args.force):
            result = train_student(seen, scenario=scenario, name=out.name, on_epoch=on_epoch)
            result.save(out)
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

    out = out_folder(args.out)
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
            scenario, out_dir=out, demos=[Path(p) for p in args.demos], executor=executor,
            on_event=print, job=job,
        )  # fmt: skip
    print(f"wrote {args.out}: policy_K/, round_K_part*.mcap, rounds.json")
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    from drive_il.learning.pipeline import run_job
    from drive_il.scenarios import load_scenario

    out = out_folder(args.out)
    scenario = load_scenario(args.scenario)
    with executor_of(args) as executor:
        run_job(
            scenario, out, executor=executor, on_event=lambda m: print(m, flush=True),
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
        disable=not _err.is_terminal,  # piped, it would leave only an empty line before any error line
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
    evaluate.add_argument(
        "--json", metavar="OUT", help="also write the metrics, and every episode's row, as JSON"
    )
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
    collect.add_argument(
        "--substeps",
        action="store_true",
        help="also log the world after every physics step (/drive_il/substep_world; larger logs)",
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

    log_check = log_commands.add_parser(
        "check", help="the structural checks of mcap doctor; exit 1 on a problem"
    )
    log_check.add_argument("files", nargs="+", metavar="LOG")
    log_check.set_defaults(run=_cmd_logs_check)
    export.add_logs_export(log_commands)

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

    report = commands.add_parser(
        "report", help="(re)write report.html, metrics.json, summary.md of a run or experiment folder"
    )
    report.add_argument("run_dir", metavar="RUN_DIR")
    report.set_defaults(run=_cmd_report)
    theory.add_commands(commands)
    export.add_commands(commands)
    return parser


def os_error_line(exc: OSError) -> str:
    """One line for a failed file operation: the path, then what the system said (disk full, permission denied)."""
    what = exc.strerror or str(exc) or type(exc).__name__
    line = f"{exc.filename}: {what}" if exc.filename else f"{type(exc).__name__}: {what}"
    return "\\n".join(line.splitlines())


def save_traceback(exc: BaseException, args: argparse.Namespace) -> Path | None:
    """Write ``exc``'s traceback (worker tracebacks included) beside the job's output, else under ``logs/``."""
    out = getattr(args, "out", None) or getattr(args, "run_dir", None)
    folders = [Path(out)] if out and Path(out).is_dir() else []
    folders += [Path("logs"), Path(tempfile.gettempdir())]
    text = "".join(traceback.format_exception(exc))
    name = f"traceback-{time.strftime('%Y%m%d-%H%M%S')}-{os.getpid()}.txt"
    for folder in folders:
        try:
            folder.mkdir(parents=True, exist_ok=True)
            (folder / name).write_text(f"drive-il {__version__}: {' '.join(sys.argv)}\n{text}")
            return folder / name
        except OSError:
            continue
    return None


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except DriveILError as exc:  # one line per problem of a file; any other user error is one line
        lines = (
            [str(p) for p in exc.problems]
            if isinstance(exc, ConfigError)
            else ["\\n".join(str(exc).splitlines())]
        )
        print("\n".join(lines), file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into `head` and closed: not an error
        sys.stderr = open(os.devnull, "w")  # noqa: SIM115
        return 0
    except OSError as exc:  # the disk is full, a folder may not be written: the user's to fix
        print(os_error_line(exc), file=sys.stderr)
        return EXIT_USER_ERROR
    except Exception as exc:  # a bug: one line here, the whole story in a file
        saved = save_traceback(exc, args)
        first = (str(exc).strip().splitlines() or [""])[0]
        where = f"traceback in {saved}" if saved is not None else "no traceback file could be written"
        print(f"internal error (a bug in drive-il): {type(exc).__name__}: {first}; {where}", file=sys.stderr)
        return EXIT_BUG


if __name__ == "__main__":
    sys.exit(main())
