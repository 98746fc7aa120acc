"""The recording loop: labelled episodes to MCAP, one part file per worker.

Each worker drives a contiguous chunk of the seeds into its own ``<stem>_part<k>.mcap``;
every episode depends only on its seed, so the data equal a serial run's. Workers on this
machine write their part files themselves, each episode durable before the next starts (a
crash loses at most the episode in progress); Ray actors ship theirs back whole and the
driver writes them, each file atomically.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from drive_il.config import Scenario
from drive_il.evaluation.records import EpisodeRecord
from drive_il.policies.registry import PolicyFactory
from drive_il.recording.writer import part_path
from drive_il.rollout.chunk import Chunk, ChunkJob, LogTarget, write_shipped
from drive_il.rollout.executors import Executor, InProcess
from drive_il.rollout.faults import guarded


def record_episodes(
    scenario: Scenario,
    factory: PolicyFactory,
    seeds: Sequence[int],
    stem: Path,
    *,
    executor: Executor | None = None,
    round_: int = 0,
    beta: float = 1.0,
    scene: bool = False,
    whole: bool = False,
    label: bool = True,
    substeps: bool = False,
    on_episode: Callable[[EpisodeRecord], None] | None = None,
) -> list[Chunk]:
    """Drive ``seeds`` with the policy from ``factory``, the expert labelling every state; chunks in seed order.

    ``label=False`` records the drive without labels, ``substeps`` the world after every physics
    step too (see :class:`~.chunk.LogTarget`).

    One chunk per worker of ``executor`` (default: this process), each into
    ``<stem>_part<k>.mcap``; with ``whole`` a single chunk writes ``stem`` itself (``drive-il collect --out``).
    Stops after ``scenario.max_consecutive_errors`` error episodes in a row (:mod:`.faults`).
    """
    executor = executor if executor is not None else InProcess()
    seeds = [int(s) for s in seeds]
    workers = max(1, min(executor.workers, len(seeds)))
    size = -(-len(seeds) // workers)
    parts = [tuple(seeds[i : i + size]) for i in range(0, len(seeds), size)]
    paths = [stem] if whole and len(parts) == 1 else [part_path(stem, k) for k in range(len(parts))]
    command = " ".join(sys.argv)
    jobs = [
        ChunkJob(
            scenario=scenario,
            factory=factory,
            seeds=part,
            log=LogTarget(
                path=path,
                ship=executor.ships_logs,
                command=command,
                round=round_,
                beta=beta,
                scene=scene,
                label=label,
                substeps=substeps,
            ),
        )
        for part, path in zip(parts, paths, strict=True)
    ]
    chunks: dict[int, Chunk] = {}
    for index, chunk in executor.drive(jobs, guarded(scenario, seeds, on_episode)):
        chunks[index] = write_shipped(chunk)
    return [chunks[k] for k in range(len(jobs))]
