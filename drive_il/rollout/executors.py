"""Where chunks of episodes run: one interface, three places.

- :class:`InProcess`: one worker, this process; no pickling, each record reported as its
  episode ends (a progress bar moves per episode);
- :class:`ProcessPool`: worker processes on this machine (``--workers N``), spawned once per
  executor, so they import torch and the simulator once for a whole job;
- :class:`~drive_il.rollout.ray_actors.RayActors`: long-lived Ray actors on a local Ray or a
  cluster (``--executor ray [--address ADDR]``); chunks ship their logs back as bytes and the
  driver writes every file, so a cluster needs no shared filesystem.

Callers build one with :func:`open_executor` and hand it down; the runner
(:func:`~drive_il.rollout.runner.run_episodes`) and the recording loop
(:func:`~drive_il.rollout.collection.record_episodes`) only ever call :meth:`Executor.drive`.
Every chunk depends only on its job, so all three give the same records and logs.
"""

from __future__ import annotations

import abc
import contextlib
import ctypes
import enum
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed

from drive_il.errors import ConfigError, Problem
from drive_il.rollout.chunk import Backends, Chunk, ChunkJob, OnRecord, drive_chunk


class ExecutorKind(enum.StrEnum):
    POOL = "pool"
    """Processes on this machine (one worker: this process)."""
    RAY = "ray"
    """Ray actors on a local Ray or a cluster."""


class Executor(abc.ABC):
    """Runs chunk jobs and hands back their chunks; a context manager that releases its workers on exit."""

    workers: int
    ships_logs: bool = False
    """True when chunks run where the driver's files are out of reach: their logs come back as bytes."""

    @abc.abstractmethod
    def drive(
        self, jobs: Sequence[ChunkJob], on_record: OnRecord | None = None
    ) -> Iterator[tuple[int, Chunk]]:
        """``(index into jobs, chunk)`` as each chunk finishes; ``on_record`` sees every record once."""

    def split(self, seeds: Sequence[int]) -> list[tuple[int, ...]]:
        """Seeds per job for independent episodes: one job per seed, so that free workers take the next."""
        return [(seed,) for seed in seeds]

    def close(self) -> None:  # noqa: B027  (optional: InProcess holds nothing)
        """Release the workers."""

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class InProcess(Executor):
    """One worker: this process, jobs one after another."""

    workers = 1

    def drive(
        self, jobs: Sequence[ChunkJob], on_record: OnRecord | None = None
    ) -> Iterator[tuple[int, Chunk]]:
        for index, job in enumerate(jobs):
            yield index, drive_chunk(job, on_record)

    def split(self, seeds: Sequence[int]) -> list[tuple[int, ...]]:
        """All seeds in one job: one backend and one policy for the whole run."""
        return [tuple(seeds)] if seeds else []

    def __str__(self) -> str:
        return "1 process"


class ProcessPool(Executor):
    """``workers`` spawned processes (not forked: torch and the simulators hold threads), one simulator each."""

    def __init__(self, *, workers: int) -> None:
        self.workers = workers
        self._pool = ProcessPoolExecutor(
            max_workers=workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_start_worker,
            initargs=(os.getpid(),),
        )

    def drive(
        self, jobs: Sequence[ChunkJob], on_record: OnRecord | None = None
    ) -> Iterator[tuple[int, Chunk]]:
        futures = {self._pool.submit(_drive_in_worker, job): index for index, job in enumerate(jobs)}
        try:
            for future in as_completed(futures):
                chunk = future.result()
                _report(chunk, on_record)
                yield futures[future], chunk
        finally:
            for future in futures:
                future.cancel()

    def close(self) -> None:
        self._pool.shutdown(cancel_futures=True)

    def __str__(self) -> str:
        return f"{self.workers} processes"


_worker_backends: Backends | None = None
"""A pool worker process's kept backend (:class:`Backends`), made by :func:`_start_worker`; None elsewhere."""


def _start_worker(parent_pid: int) -> None:
    """Pool worker initializer: end with the parent, and keep one backend for every chunk this process drives."""
    global _worker_backends
    die_with_parent(parent_pid)
    _worker_backends = Backends()


def _drive_in_worker(job: ChunkJob) -> Chunk:
    return drive_chunk(job, backends=_worker_backends)


PARENT_POLL_S = 1.0
"""How often a worker checks that its parent still lives, where the OS cannot be asked to tell it [s]."""


def die_with_parent(parent_pid: int) -> None:
    """Worker initializer: end this process when ``parent_pid`` dies, however it dies (kill -9 included).

    Without it, pool workers outlived a killed job under PID 1 and went on writing its round logs.
    On Linux the kernel sends SIGKILL on the parent's death (``PR_SET_PDEATHSIG``); everywhere a daemon
    thread also polls the parent's PID. The multiprocessing resource tracker exits by itself once
    its last client (the parent and these workers) is gone.
    """
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() != parent_pid:  # the parent died before the request was in place
        os._exit(1)

    def watch() -> None:
        while os.getppid() == parent_pid:
            time.sleep(PARENT_POLL_S)
        os._exit(1)

    threading.Thread(target=watch, name="die-with-parent", daemon=True).start()


PR_SET_PDEATHSIG = 1
"""``prctl`` option: the signal the kernel sends a process when its parent dies (linux/prctl.h)."""


def _report(chunk: Chunk, on_record: OnRecord | None) -> None:
    """A remote chunk's records, reported to ``on_record`` when the chunk comes back."""
    if on_record is not None:
        for record in chunk.records:
            on_record(record)


def open_executor(kind: ExecutorKind, *, workers: int, address: str | None = None) -> Executor:
    """The executor ``kind`` with ``workers`` workers; user errors (no Ray, a bad address) are DriveILErrors."""
    if workers < 1:
        raise ConfigError([Problem("--workers", "", f"must be at least 1, got {workers}")])
    if kind is ExecutorKind.RAY:
        from drive_il.rollout.ray_actors import RayActors

        return RayActors(workers=workers, address=address)
    if address is not None:
        raise ConfigError([Problem("--address", "", "only with --executor ray")])
    return InProcess() if workers == 1 else ProcessPool(workers=workers)
