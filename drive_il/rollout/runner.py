"""The parallel runner: scenario + policy factory + seeds in, episode records out, in seed order.

Every episode depends only on its seed (:mod:`.episode`) and :func:`run_episodes` builds its
own backends, so a process pool (and later Ray) can drive any seed and give the records a
serial run gives.
"""

from __future__ import annotations

import contextlib
import multiprocessing
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed

from drive_il.config import Scenario
from drive_il.evaluation.records import EpisodeRecord
from drive_il.policies.registry import PolicyFactory
from drive_il.rollout.episode import run_episode
from drive_il.sim.factory import make_backend


def rollout_pool(workers: int) -> ProcessPoolExecutor:
    """A process pool to share across a job's roll-outs (``pool=`` of :func:`run_episodes` and friends).

    Spawned, not forked (torch and the simulators hold threads); each worker imports torch and
    the simulator once, about 2.3 s, instead of once per evaluation or DAgger round.
    """
    return ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"))


@contextlib.contextmanager
def executor(pool: Executor | None, workers: int) -> Iterator[Executor]:
    """``pool`` if the caller shares one, else a fresh :func:`rollout_pool` closed on exit."""
    if pool is not None:
        yield pool
        return
    with rollout_pool(workers) as own:
        yield own


def run_episodes(
    scenario: Scenario,
    policy_factory: PolicyFactory,
    seeds: Sequence[int] | Iterable[int],
    *,
    workers: int = 1,
    on_episode: Callable[[EpisodeRecord], None] | None = None,
    pool: Executor | None = None,
) -> list[EpisodeRecord]:
    """Drive one episode per seed and return the records in seed order.

    With ``workers > 1`` the seeds are spread over a process pool (one simulator per
    process, as libsumo requires), ``pool`` when given; every episode depends only on its
    seed, so the records equal a serial run's. ``policy_factory`` must then be picklable.
    """
    seeds = [int(s) for s in seeds]
    if workers <= 1 or len(seeds) <= 1:
        return _run_serial(scenario, policy_factory, seeds, on_episode)
    with executor(pool, min(workers, len(seeds))) as pool:
        futures = {pool.submit(_run_serial, scenario, policy_factory, [seed], None): seed for seed in seeds}
        by_seed: dict[int, EpisodeRecord] = {}
        for future in as_completed(futures):
            (record,) = future.result()
            by_seed[futures[future]] = record
            if on_episode is not None:
                on_episode(record)
    return [by_seed[seed] for seed in seeds]


def _run_serial(
    scenario: Scenario,
    policy_factory: PolicyFactory,
    seeds: list[int],
    on_episode: Callable[[EpisodeRecord], None] | None,
) -> list[EpisodeRecord]:
    policy = policy_factory(scenario)
    records = []
    with make_backend(scenario) as backend:
        for seed in seeds:
            record = run_episode(backend, scenario, policy, seed)
            records.append(record)
            if on_episode is not None:
                on_episode(record)
    return records
