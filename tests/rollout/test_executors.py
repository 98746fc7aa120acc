"""This process, a process pool and a local Ray give the same records, metrics, tallies and logs for the same seeds."""

from __future__ import annotations

import logging
from functools import partial
from pathlib import Path

import pytest
import ray

from drive_il.evaluation.metrics import summarize
from drive_il.learning.bc import train_student
from drive_il.learning.dagger import make_mixed
from drive_il.learning.students import StudentFiles
from drive_il.policies.registry import policy_factory
from drive_il.recording.dataset import load_dataset
from drive_il.rollout.collection import record_episodes
from drive_il.rollout.decision import Tally
from drive_il.rollout.executors import Executor, InProcess, ProcessPool
from drive_il.rollout.ray_actors import RayActors
from drive_il.rollout.runner import run_episodes
from drive_il.scenarios import load_scenario

from .conftest import same_episode

SEEDS = (40, 41, 42)


@pytest.fixture(scope="module")
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False, logging_level=logging.ERROR, log_to_driver=False)
    yield
    ray.shutdown()


def _drive(executor: Executor, scenario, student: Path, out: Path):
    """The expert evaluated, then DAgger's mixture (beta 0.5, safety gate) recorded: both kinds of job."""
    records = run_episodes(scenario, policy_factory("expert"), SEEDS, executor=executor)
    mixed = partial(make_mixed, StudentFiles.read(student), 0.5)
    chunks = record_episodes(
        scenario, mixed, SEEDS, out / "round.mcap", executor=executor, round_=1, beta=0.5
    )
    return records, chunks


def _metrics(records) -> dict:
    return {k: v for k, v in summarize(records).to_json().items() if "decision_ms" not in k}


def test_one_worker_a_pool_and_ray_agree(local_ray, tmp_path: Path):
    s = load_scenario("highway")
    scenario = s.model_copy(
        update={
            "road": s.road.model_copy(update={"duration_s": 4}),
            "student": s.student.model_copy(update={"epochs": 2, "hidden": (8,)}),
        }
    )
    (demos,) = record_episodes(scenario, policy_factory("expert"), SEEDS, tmp_path / "demos.mcap")
    student = train_student(load_dataset([demos.path]), scenario=scenario, name="s").save(tmp_path / "s")

    serial = _drive(InProcess(), scenario, student, tmp_path / "serial")
    with ProcessPool(workers=2) as pool:
        pooled = _drive(pool, scenario, student, tmp_path / "pool")
    with RayActors(workers=2) as actors:
        on_ray = _drive(actors, scenario, student, tmp_path / "ray")

    (serial_chunk,) = serial[1]
    for records, chunks in (pooled, on_ray):
        assert all(same_episode(a, b) for a, b in zip(serial[0], records, strict=True))
        assert _metrics(records) == _metrics(serial[0])
        assert [r.seed for c in chunks for r in c.records] == list(SEEDS)
        recorded = [r for c in chunks for r in c.records]
        assert all(same_episode(a, b) for a, b in zip(serial_chunk.records, recorded, strict=True))
        assert sum((c.tally for c in chunks), Tally()) == serial_chunk.tally
    # Ray's actors shipped their part files back; the driver wrote them, identical to the pool's own.
    assert (
        [c.path.name for c in on_ray[1]]
        == [c.path.name for c in pooled[1]]
        == ["round_part0.mcap", "round_part1.mcap"]
    )
    assert all(a.path.read_bytes() == b.path.read_bytes() for a, b in zip(pooled[1], on_ray[1], strict=True))
    assert all(c.shipped is None for c in on_ray[1]) and not list((tmp_path / "ray").glob(".*"))
    one, parts = load_dataset([serial_chunk.path]), load_dataset([c.path for c in on_ray[1]])
    assert (one.label_meta == parts.label_meta).all() and (one.observations == parts.observations).all()
