"""``drive-il``: the scenario runner.

User errors (every :class:`~drive_il.errors.DriveILError`) print one line per
problem on stderr and exit with code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from drive_il import __version__
from drive_il.errors import ConfigError, DriveILError, Problem

EXIT_USER_ERROR = 2

# Piped output (CI logs, files) gets wide tables instead of rich's 80-column default.
_out = Console(width=None if sys.stdout.isatty() else 200, soft_wrap=True)
_err = Console(stderr=True)


def _cmd_scenarios_list(args: argparse.Namespace) -> int:
    from drive_il.config import parse_scenario, shipped_scenarios

    for name, path in shipped_scenarios().items():
        try:
            description = parse_scenario(path.read_text(), source=str(path)).description
        except ConfigError as exc:
            description = f"[invalid: {exc.problems[0].message}]"
        print(f"{name:<22} {description}")
    return 0


def _cmd_scenarios_check(args: argparse.Namespace) -> int:
    from drive_il.config import load_scenario

    failed = False
    for file in args.files:
        if not Path(file).is_file():
            print(f"{file}: no such file", file=sys.stderr)
            failed = True
            continue
        try:
            scenario = load_scenario(file)
        except ConfigError as exc:
            for problem in exc.problems:
                print(problem, file=sys.stderr)
            failed = True
        else:
            print(f"{file}: ok ({scenario.name}, {scenario.backend.value}, {scenario.road.env_id})")
    return EXIT_USER_ERROR if failed else 0


def _seeds(scenario, episodes: int, seed: int | None) -> list[int]:
    if episodes < 1:
        raise ConfigError([Problem("--episodes", "", f"must be at least 1, got {episodes}")])
    if seed is None:
        return scenario.seeds.eval.seeds(episodes) if episodes <= scenario.seeds.eval.count else []
    return list(range(seed, seed + episodes))


def _cmd_eval(args: argparse.Namespace) -> int:
    from drive_il.config import load_scenario
    from drive_il.evaluation.metrics import summarize
    from drive_il.evaluation.report import summary_table
    from drive_il.evaluation.runner import run_episodes
    from drive_il.policies.registry import policy_factory

    scenario = load_scenario(args.scenario)
    factory = policy_factory(args.policy)
    seeds = _seeds(scenario, args.episodes, args.seed)
    if not seeds:
        raise ConfigError(
            [Problem("--episodes", "", f"{scenario.name} has {scenario.seeds.eval.count} evaluation seeds")]
        )
    with _progress() as progress:
        task = progress.add_task(f"{scenario.name} / {args.policy}", total=len(seeds))
        records = run_episodes(
            scenario, factory, seeds, workers=args.workers, on_episode=lambda r: progress.advance(task)
        )
    summary = summarize(records)
    _out.print(summary_table([summary]))
    if args.json:
        out = Path(args.json)
        out.parent.mkdir(parents=True, exist_ok=True)
        payload = summary.to_json() | {"seeds": seeds, "drive_il_version": __version__}
        out.write_text(json.dumps(payload, indent=2) + "\n")
        _out.print(f"wrote {out}")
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
    check = scenario_commands.add_parser("check", help="validate files; one line per problem, exit 2 if any")
    check.add_argument("files", nargs="+", metavar="FILE")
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
    evaluate.add_argument("--workers", type=int, default=1, help="worker processes (default 1)")
    evaluate.add_argument("--json", metavar="OUT", help="also write the metrics as JSON")
    evaluate.set_defaults(run=_cmd_eval)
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


if __name__ == "__main__":
    sys.exit(main())
