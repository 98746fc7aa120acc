"""Shared helpers for the learner tests: a cut-down default scenario, random labelled sensor arrays,
a tiny student trained on them, the first state of a real highway-env episode."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from drive_il.config import Scenario
from drive_il.learning.bc import train_student
from drive_il.recording.dataset import Dataset
from drive_il.rollout.episode import sensor_rng
from drive_il.scenarios import load_scenario
from drive_il.sensors import make_sensor
from drive_il.sim.backend import Backend
from drive_il.sim.factory import make_backend


def tiny_highway(
    *,
    duration_s: float,
    epochs: int = 3,
    hidden: tuple[int, ...] = (16,),
    dagger: dict | None = None,
    **sections,
) -> Scenario:
    """The shipped highway scenario with short episodes and a tiny student, plus any section overrides.

    ``sections`` maps a scenario section (``aggrevate``, ``exp_weights``...) to the fields to change.
    """
    s = load_scenario("highway")
    update = {
        "road": s.road.model_copy(update={"duration_s": duration_s}),
        "student": s.student.model_copy(update={"epochs": epochs, "hidden": hidden}),
        "dagger": s.dagger.model_copy(update=dagger or {}),
    }
    update |= {name: getattr(s, name).model_copy(update=values) for name, values in sections.items()}
    return s.model_copy(update=update)


def random_labels(
    spec,
    rng: np.random.Generator,
    *,
    n: int = 300,
    collides: bool = False,
    present: bool = False,
    continuous: bool = False,
) -> Dataset:
    """``n`` random sensor arrays with random expert labels (and random collision flags).

    ``continuous``: labels are (acceleration [m/s^2], steering [rad]) pairs instead of meta-actions.
    """
    obs = rng.normal(size=(n, *spec.shape)).astype(np.float32)
    if present:
        obs[:, 1:, 0] = 1.0
    return Dataset(
        observations=obs,
        label_meta=np.full(n, -1, np.int8) if continuous else rng.integers(0, 5, n).astype(np.int8),
        label_continuous=(
            rng.uniform(-0.5, 0.5, (n, 2)).astype(np.float32)
            if continuous
            else np.full((n, 2), np.nan, np.float32)
        ),
        executed_meta=np.zeros(n, np.int8),
        executed_continuous=np.zeros((n, 2), np.float32),
        expert_drove=np.ones(n, bool),
        weight=np.ones(n, np.float32),
        episode=np.arange(n) // 30,
        step=np.zeros(n, np.int32),
        round=np.zeros(n, np.int32),
        seed=np.zeros(n, np.int64),
        spec=spec,
        action_space="continuous" if continuous else "discrete_meta",
        sources=(("synthetic", "0" * 64),),
        label_collides=(rng.random((n, 5)) < 0.5).astype(np.int8) if collides else None,
    )


def random_student(scenario: Scenario, folder: Path) -> Path:
    """A tiny student trained on random labels, saved to ``folder``: any student drives, none well."""
    spec = make_sensor(scenario.sensor).spec
    result = train_student(random_labels(spec, np.random.default_rng(0)), scenario=scenario, name=folder.name)
    return result.save(folder)


@contextlib.contextmanager
def first_state(scenario: Scenario, seed: int) -> Iterator[tuple[Backend, np.ndarray]]:
    """The live backend just reset to ``seed``, and the student's sensor array of that first world."""
    with make_backend(scenario) as backend:
        world = backend.reset(seed)
        sensor = make_sensor(scenario.sensor)
        sensor.reset(sensor_rng(seed))
        yield backend, sensor.observe(world)
