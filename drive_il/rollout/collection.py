"""The recording loop: labelled episodes to MCAP, split over workers (one simulator and one file each).

Each worker drives a contiguous chunk of the seeds into its own ``<stem>_part<k>.mcap``;
every episode depends only on its seed, so the data equal a serial run's, and a crash of one
worker loses at most the episode it was driving.
"""

from __future__ import annotations

from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path

from drive_il.config import Scenario
from drive_il.evaluation.records import EpisodeRecord
from drive_il.experts.expert import Expert
from drive_il.policies.registry import PolicyFactory
from drive_il.recording.writer import LogWriter
from drive_il.rollout.decision import Tally
from drive_il.rollout.episode import Recording, run_episode
from drive_il.rollout.runner import executor
from drive_il.sensors import make_sensor
from drive_il.sim.factory import make_backend


@dataclass(frozen=True)
class Chunk:
    """What one worker drove and counted."""

    path: Path
    records: list[EpisodeRecord]
    tally: Tally
    """The driving policy's counts; for a policy that counts nothing, just its steps."""


def _record(
    scenario: Scenario, factory: PolicyFactory, seeds: list[int], path: Path, round_: int, beta: float
) -> Chunk:
    policy = factory(scenario)
    # Asked only for states whose decision carries no label: the expert and DAgger's mixtures label their own.
    labeler = Expert.for_scenario(scenario)
    records = []
    spec = make_sensor(scenario.sensor).spec
    with (
        make_backend(scenario) as backend,
        LogWriter(
            path, scenario=scenario, sensor_spec=spec, backend_version=backend.version, scene=False
        ) as log,
    ):
        for seed in seeds:
            recording = Recording(log=log, labeler=labeler, round=round_, beta=beta)
            records.append(run_episode(backend, scenario, policy, seed, recording=recording))
    tally = policy.tally()
    return Chunk(
        path=path,
        records=records,
        tally=tally if tally is not None else Tally(steps=sum(r.steps for r in records)),
    )


def record_episodes(
    scenario: Scenario,
    factory: PolicyFactory,
    seeds: list[int],
    stem: Path,
    *,
    workers: int = 2,
    round_: int = 0,
    beta: float = 1.0,
    pool: Executor | None = None,
) -> list[Chunk]:
    """Drive ``seeds`` with the policy from ``factory``, the expert labelling every state.

    With several workers each writes its own part file, in ``pool`` when the caller shares one.
    """
    workers = max(1, min(workers, len(seeds)))
    size = -(-len(seeds) // workers)
    chunks = [seeds[i : i + size] for i in range(0, len(seeds), size)]
    paths = [stem.with_name(f"{stem.stem}_part{k}.mcap") for k in range(len(chunks))]
    if workers == 1:
        return [_record(scenario, factory, chunks[0], paths[0], round_, beta)]
    with executor(pool, workers) as pool:
        futures = [
            pool.submit(_record, scenario, factory, c, p, round_, beta)
            for c, p in zip(chunks, paths, strict=True)
        ]
        return [f.result() for f in futures]
