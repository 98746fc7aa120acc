"""The runner: scenario + policy factory + seeds in, episode records out, in seed order.

Every episode depends only on its seed (:mod:`.episode`), so the executor may spread the
seeds over any workers (:mod:`.executors`) and the records equal a serial run's.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence

from drive_il.config import Scenario
from drive_il.evaluation.records import EpisodeRecord
from drive_il.policies.registry import PolicyFactory
from drive_il.rollout.chunk import ChunkJob
from drive_il.rollout.executors import Executor, InProcess
from drive_il.rollout.faults import guarded


def run_episodes(
    scenario: Scenario,
    policy_factory: PolicyFactory,
    seeds: Sequence[int] | Iterable[int],
    *,
    executor: Executor | None = None,
    on_episode: Callable[[EpisodeRecord], None] | None = None,
) -> list[EpisodeRecord]:
    """Drive one episode per seed on ``executor`` (default: this process) and return the records in seed order.

    ``policy_factory`` must be picklable for an executor with workers elsewhere; ``on_episode``
    sees each record as it arrives. Error episodes come back as records; after
    ``scenario.max_consecutive_errors`` of them in a row the run stops (:mod:`.faults`).
    """
    executor = executor if executor is not None else InProcess()
    seeds = [int(s) for s in seeds]
    jobs = [ChunkJob(scenario=scenario, factory=policy_factory, seeds=s) for s in executor.split(seeds)]
    by_seed: dict[int, EpisodeRecord] = {}
    for _, chunk in executor.drive(jobs, guarded(scenario, seeds, on_episode)):
        by_seed |= {record.seed: record for record in chunk.records}
    return [by_seed[seed] for seed in seeds]
