"""Record labelled episodes to MCAP, split over worker processes (one simulator and one file each).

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
from drive_il.evaluation.runner import Recording, executor, run_episode
from drive_il.experts.expert import Expert
from drive_il.policies.registry import PolicyFactory
from drive_il.recording.writer import LogWriter
from drive_il.sensors import make_sensor
from drive_il.sim.factory import make_backend


@dataclass(frozen=True)
class Chunk:
    """What one worker drove and counted."""

    path: Path
    records: list[EpisodeRecord]
    steps: int
    expert_steps: int
    agreements: int
    takeovers: int
    rollout_steps: int = 0
    """Simulator steps spent on clones (AggreVaTe's cost-to-go roll-outs)."""


def _record(
    scenario: Scenario, factory: PolicyFactory, seeds: list[int], path: Path, round_: int, beta: float
) -> Chunk:
    policy = factory(scenario)
    expert = (
        policy
        if isinstance(policy, Expert)
        else getattr(policy, "expert", None) or Expert.for_scenario(scenario)
    )
    records, takeovers = [], 0
    spec = make_sensor(scenario.sensor).spec
    with (
        make_backend(scenario) as backend,
        LogWriter(
            path, scenario=scenario, sensor_spec=spec, backend_version=backend.version, scene=False
        ) as log,
    ):
        for seed in seeds:
            recording = Recording(log=log, labeler=expert, round=round_, beta=beta)
            records.append(run_episode(backend, scenario, policy, seed, recording=recording))
            gate = getattr(policy, "gate", None)
            takeovers += gate.takeovers if gate is not None else 0
    return Chunk(
        path=path,
        records=records,
        steps=getattr(policy, "steps", sum(r.steps for r in records)),
        expert_steps=getattr(policy, "expert_steps", 0),
        agreements=getattr(policy, "agreements", 0),
        takeovers=takeovers,
        rollout_steps=getattr(policy, "rollout_steps", 0),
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
