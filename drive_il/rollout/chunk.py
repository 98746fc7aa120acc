"""A chunk of episodes: the one unit of work every executor runs, here, in a worker process or in a Ray actor.

A :class:`ChunkJob` says everything a chunk depends on (scenario, a picklable policy factory,
seeds, and where its log goes), so the chunk's records and log are the same wherever it runs.
A chunk driven on another machine cannot write the driver's files: with ``LogTarget.ship``
it writes its MCAP file to a private temporary file and returns the bytes in the
:class:`Chunk`, for the driver to put at ``LogTarget.path`` (:func:`write_shipped`).
"""

from __future__ import annotations

import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

from drive_il.config import Scenario
from drive_il.evaluation.records import EpisodeRecord
from drive_il.experts.factory import make_expert
from drive_il.jobs import files
from drive_il.policies.base import Policy
from drive_il.policies.registry import PolicyFactory
from drive_il.recording.writer import LogWriter
from drive_il.rollout.decision import Tally
from drive_il.rollout.episode import Recording, run_episode
from drive_il.sensors import make_sensor
from drive_il.sim.backend import Backend
from drive_il.sim.factory import make_backend

OnRecord = Callable[[EpisodeRecord], None]


@dataclass(frozen=True, kw_only=True)
class LogTarget:
    """Where and how a chunk records its episodes (expert-labelled) to MCAP.

    Attributes:
        path: the part file's path on the driver's machine.
        ship: write to a temporary file and return the bytes instead of writing ``path`` (remote workers).
        command: the command line recorded in the log's metadata (the driver's, wherever the chunk runs).
        round, beta: the DAgger round and mixing probability recorded with every episode.
        scene: also write the ``/foxglove/scene`` topic.
        label: the expert labels every state the policy does not label itself; False records
            the drive alone (the report's episode clips: pictures need no labels, and labelling
            a student's episode costs an expert plan per step).
        substeps: also write the world after every physics step (``/drive_il/substep_world``),
            which the report's animations draw; the backend builds a world per physics step for it.
    """

    path: Path
    ship: bool
    command: str
    round: int = 0
    beta: float = 1.0
    scene: bool = False
    label: bool = True
    substeps: bool = False


@dataclass(frozen=True, kw_only=True)
class ChunkJob:
    """Drive ``seeds`` in order with one policy from ``factory`` on one backend; record them to ``log`` if set."""

    scenario: Scenario
    factory: PolicyFactory
    seeds: tuple[int, ...]
    log: LogTarget | None = None


@dataclass(frozen=True, kw_only=True)
class Chunk:
    """What one chunk drove and counted.

    Attributes:
        records: one per seed, in the job's seed order.
        tally: the driving policy's counts; for a policy that counts nothing, just its steps.
        path: the chunk's MCAP file (None when it was not recorded).
        shipped: the file's bytes while they travel to the driver (None once written, or when not shipped).
    """

    records: list[EpisodeRecord]
    tally: Tally
    path: Path | None = None
    shipped: bytes | None = field(default=None, repr=False)


class Backends:
    """The backend a long-lived worker (a pool process, a Ray actor) keeps from one chunk to the next.

    Building a highway-env backend costs about a fifth of an expert episode on ``highway``, and a
    chunk is often a single seed (so that free workers take the next), so rebuilding it per chunk
    made one pool worker 18% slower than this process driving the same seeds. A reset starts every
    episode from its seed alone, so a kept backend drives the same episodes as a fresh one. One at a
    time: a chunk of another scenario closes it first (libsumo holds one simulation per process).
    """

    def __init__(self) -> None:
        self._scenario: Scenario | None = None
        self._backend: Backend | None = None

    def get(self, scenario: Scenario) -> Backend:
        if self._backend is None or self._scenario != scenario:
            self.close()
            self._backend = make_backend(scenario)
            self._scenario = scenario
        return self._backend

    def close(self) -> None:
        if self._backend is not None:
            self._backend.close()
        self._backend = self._scenario = None


def drive_chunk(
    job: ChunkJob, on_record: OnRecord | None = None, *, backends: Backends | None = None
) -> Chunk:
    """Run ``job``; ``on_record`` sees each record as soon as its episode ends (in-process runs only).

    With ``backends`` the chunk drives on the worker's kept backend, else on a fresh one it closes.
    """
    if backends is not None:
        return _drive_job(job, backends.get(job.scenario), on_record)
    with make_backend(job.scenario) as backend:
        return _drive_job(job, backend, on_record)


def _drive_job(job: ChunkJob, backend: Backend, on_record: OnRecord | None) -> Chunk:
    policy = job.factory(job.scenario)
    if job.log is None:
        records = [_drive(backend, job, policy, seed, None, on_record) for seed in job.seeds]
        return Chunk(records=records, tally=_tally(policy, records))
    if not job.log.ship:
        records = _record(backend, job, policy, job.log.path, on_record)
        return Chunk(records=records, tally=_tally(policy, records), path=job.log.path)
    with tempfile.TemporaryDirectory(prefix="drive_il_chunk_") as folder:
        local = Path(folder) / job.log.path.name
        records = _record(backend, job, policy, local, on_record)
        shipped = local.read_bytes()
    return Chunk(records=records, tally=_tally(policy, records), path=job.log.path, shipped=shipped)


def _record(
    backend: Backend, job: ChunkJob, policy: Policy, path: Path, on_record: OnRecord | None
) -> list[EpisodeRecord]:
    target = job.log
    # Asked only for states whose decision carries no label: the expert and DAgger's mixtures label their own.
    labeler = make_expert(job.scenario) if target.label else None
    spec = make_sensor(job.scenario.sensor).spec
    with LogWriter(
        path,
        scenario=job.scenario,
        sensor_spec=spec,
        backend_version=backend.version,
        command=target.command,
        scene=target.scene,
    ) as log:
        recording = Recording(log=log, labeler=labeler, round=target.round, beta=target.beta)
        if target.substeps:
            backend.record_substeps(True)
        try:
            return [_drive(backend, job, policy, seed, recording, on_record) for seed in job.seeds]
        finally:
            backend.record_substeps(False)  # a kept backend drives the next chunk without them


def _drive(
    backend: Backend,
    job: ChunkJob,
    policy: Policy,
    seed: int,
    recording: Recording | None,
    on_record: OnRecord | None,
) -> EpisodeRecord:
    record = run_episode(backend, job.scenario, policy, seed, recording=recording)
    if on_record is not None:
        on_record(record)
    return record


def _tally(policy: Policy, records: list[EpisodeRecord]) -> Tally:
    tally = policy.tally()
    return tally if tally is not None else Tally(steps=sum(r.steps for r in records))


def write_shipped(chunk: Chunk) -> Chunk:
    """Put a shipped chunk's log at its path, atomically (a temporary file, fsynced, then renamed); drop the bytes."""
    if chunk.shipped is None:
        return chunk
    files.write_bytes(chunk.path, chunk.shipped)
    return replace(chunk, shipped=None)
