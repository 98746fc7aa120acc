"""Chunks of episodes on Ray: one long-lived actor per worker, on a local Ray or a cluster.

Each actor is a Python process that imports torch and the simulator on its first chunk and
keeps them for the executor's lifetime (a DAgger run's rounds, a main job's evaluations).
Chunks ship their MCAP logs back as bytes (``ships_logs``): the driver writes every file, so
the nodes share no filesystem. What the nodes do need: the same drive-il install (torch
first), and for a SUMO scenario its network and route files at the same paths.

Ray is optional (``pip install 'drive-il[ray]'``): it is imported only when this executor is
opened, and a missing Ray, a malformed or unreachable ``--address`` or a cluster with fewer
CPUs than workers is an :class:`~drive_il.errors.ExecutorError`, one line for the user.
"""

from __future__ import annotations

import logging
import os
import socket
from collections.abc import Iterator, Sequence
from typing import Any

from drive_il.errors import DriveILError, ExecutorError
from drive_il.rollout.chunk import Backends, Chunk, ChunkJob, OnRecord, drive_chunk
from drive_il.rollout.executors import Executor, _report
from drive_il.rollout.reaper import start_reaper

CONNECT_TIMEOUT_S = 5.0
"""How long to wait for a TCP answer from ``--address`` before calling it unreachable [s] (Ray itself retries for minutes)."""


class _Actor:
    """The body of one Ray actor: drives the chunks it is given, in its own process, on one kept backend."""

    def __init__(self) -> None:
        self._backends = Backends()

    def drive(self, index: int, job: ChunkJob) -> tuple[int, Chunk]:
        return index, drive_chunk(job, backends=self._backends)


class RayActors(Executor):
    """``workers`` Ray actors of one CPU each; connects to ``address`` ("auto", "host:port") or starts a local Ray."""

    ships_logs = True

    def __init__(self, *, workers: int, address: str | None = None) -> None:
        ray = _import_ray()
        self.workers = workers
        self._ray = ray
        self._actors: list[Any] = []
        self._owns_runtime = not ray.is_initialized()
        if self._owns_runtime:
            _init(ray, address=address, workers=workers)
        cpus = ray.cluster_resources().get("CPU", 0.0)
        if cpus < workers:
            self.close()
            where = f"the Ray cluster at {address}" if address else "the local Ray"
            raise ExecutorError(f"--workers {workers}: {where} has {cpus:g} CPUs")
        actor = ray.remote(num_cpus=1)(_Actor)
        self._actors = [actor.remote() for _ in range(workers)]

    def drive(
        self, jobs: Sequence[ChunkJob], on_record: OnRecord | None = None
    ) -> Iterator[tuple[int, Chunk]]:
        from ray.exceptions import RayTaskError
        from ray.util import ActorPool

        pool = ActorPool(self._actors)
        results = pool.map_unordered(lambda actor, item: actor.drive.remote(*item), list(enumerate(jobs)))
        while True:
            try:
                index, chunk = next(results)
            except StopIteration:
                return
            except (
                RayTaskError
            ) as exc:  # a user error inside a chunk stays one line; a bug keeps its traceback
                if isinstance(exc.cause, DriveILError):
                    raise exc.cause from None
                raise
            _report(chunk, on_record)
            yield index, chunk

    def close(self) -> None:
        for actor in self._actors:
            self._ray.kill(actor)
        self._actors = []
        if self._owns_runtime and self._ray.is_initialized():
            self._ray.shutdown()

    def __str__(self) -> str:
        return f"{self.workers} Ray actors"


def _import_ray() -> Any:
    try:
        import ray
    except ImportError:
        raise ExecutorError(
            "--executor ray: Ray is not installed (pip install 'drive-il[ray]', or 'ray' itself)"
        ) from None
    return ray


def _init(ray: Any, *, address: str | None, workers: int) -> None:
    """Connect to ``address``, or start a local Ray with at least ``workers`` CPUs (as a pool may oversubscribe)."""
    options: dict[str, Any] = {
        "include_dashboard": False,
        "logging_level": logging.ERROR,
        "log_to_driver": False,
    }
    if address is None:
        options["num_cpus"] = max(workers, os.cpu_count() or 1)
        start_reaper()  # a local Ray's agents outlive a killed driver; the reaper ends them
    else:
        _check_reachable(address)
        options["address"] = address
    try:
        ray.init(**options)
    except (ConnectionError, ValueError, RuntimeError) as exc:
        raise ExecutorError(f"--address {address}: {_first_line(exc)}") from None


def _check_reachable(address: str) -> None:
    """Refuse at once an address nobody answers on (Ray would retry it for minutes, printing as it goes)."""
    if address in ("auto", "local"):
        return
    host, sep, port = address.removeprefix("ray://").rpartition(":")
    if not sep or not host or not port.isdigit():
        raise ExecutorError(f"--address {address}: expected auto, HOST:PORT or ray://HOST:PORT")
    try:
        socket.create_connection((host, int(port)), timeout=CONNECT_TIMEOUT_S).close()
    except OSError as exc:
        raise ExecutorError(
            f"--address {address}: no Ray cluster answers there ({exc.strerror or exc})"
        ) from None


def _first_line(exc: BaseException) -> str:
    return (str(exc).strip().splitlines() or [type(exc).__name__])[0]
