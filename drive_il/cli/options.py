"""The options every command that drives episodes shares: how many workers, where they run, and lists of seeds."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from drive_il.errors import ConfigError, Problem

if TYPE_CHECKING:
    from drive_il.rollout.executors import Executor

EXECUTORS = ("pool", "ray")
"""The values of :class:`~drive_il.rollout.executors.ExecutorKind` (spelled out: the parser is built before anything heavy is imported)."""


def parse_seed_list(text: str) -> list[int]:
    """Comma-separated distinct non-negative integers (``"0,1,2"``); a ValueError that quotes ``text`` if not."""
    try:
        seeds = [int(s) for s in text.split(",")]
    except ValueError:
        raise ValueError(f"{text!r}: expected comma-separated integers, e.g. 0,1,2") from None
    if len(set(seeds)) != len(seeds) or min(seeds) < 0:
        raise ValueError(f"{text!r}: expected distinct seeds, none negative")
    return seeds


def seed_list(text: str) -> list[int]:
    """:func:`parse_seed_list` as an argparse ``type``: a bad list is argparse's one-line usage error."""
    try:
        return parse_seed_list(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def add_executor_options(parser: argparse.ArgumentParser, *, workers: int) -> None:
    parser.add_argument(
        "--workers", type=int, default=workers, help=f"workers: processes or Ray actors (default {workers})"
    )
    parser.add_argument(
        "--executor",
        choices=EXECUTORS,
        default="pool",
        help="pool: processes on this machine, one worker runs in this process (default); "
        "ray: long-lived Ray actors, on a local Ray or the cluster at --address",
    )
    parser.add_argument(
        "--address",
        metavar="ADDR",
        default=None,
        help="with --executor ray: a running cluster (auto, HOST:PORT, ray://HOST:PORT); default: a local Ray",
    )


def executor_of(args: argparse.Namespace) -> Executor:
    """The executor the options ask for (a context manager); a wrong choice is a one-line user error."""
    from drive_il.rollout.executors import ExecutorKind, open_executor

    return open_executor(ExecutorKind(args.executor), workers=args.workers, address=args.address)


def add_output_options(parser: argparse.ArgumentParser) -> None:
    """``--resume`` / ``--force``: what to do with an ``--out`` folder that already holds something."""
    group = parser.add_mutually_exclusive_group()
    group.add_argument(
        "--resume",
        action="store_true",
        help="continue the job recorded in --out, reusing every finished step",
    )
    group.add_argument("--force", action="store_true", help="replace what --out holds")


def claim_output(args: argparse.Namespace, *, kind: str, scenario_hash: str):
    """The :class:`~drive_il.jobs.folder.JobFolder` for ``args.out`` (a context manager holding its lock)."""
    import sys

    from drive_il.jobs.folder import JobFolder

    return JobFolder(
        args.out,
        kind=kind,
        scenario_hash=scenario_hash,
        command=" ".join(sys.argv),
        resume=args.resume,
        force=args.force,
    )


def out_folder(out: str) -> Path:
    """``--out`` of a command that writes a folder, refused up front when it names a file."""
    path = Path(out)
    if path.exists() and not path.is_dir():
        raise ConfigError([Problem("--out", "", f"{out} is a file; give a folder")])
    return path
