"""Physics sub-steps on request (``Backend.record_substeps``), on real highway-env and real libsumo.

Asking must not change the episode: the decision worlds are compared bit for bit with a run that
did not ask, on both highway-env engines and on SUMO.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from drive_il.config import Engine
from drive_il.rollout.engine_check import with_engine
from drive_il.scenarios import load_scenario
from drive_il.sim.actions import MetaAction
from drive_il.sim.factory import make_backend

ACTIONS = [
    MetaAction.LANE_LEFT,
    MetaAction.FASTER,
    MetaAction.LANE_RIGHT,
    MetaAction.IDLE,
    MetaAction.SLOWER,
] * 2


def _drive(backend, seed: int, actions, *, substeps: bool) -> tuple[list, list]:
    """Decision worlds (reset's first) and each step's sub-step worlds."""
    backend.record_substeps(substeps)
    worlds, frames = [backend.reset(seed)], []
    for action in actions:
        result = backend.step(action)
        worlds.append(result.world)
        frames.append(result.substeps)
        if result.done:
            break
    return worlds, frames


def _same(first: list, second: list) -> None:
    assert len(first) == len(second)
    for a, b in zip(first, second, strict=True):
        assert a.same_as(b) == (True, "")


def _check_frames(worlds: list, frames: list, per_decision: int, dt_s: float) -> None:
    """Each decision has ``per_decision - 1`` sub-step worlds, one physics step apart, between its two worlds."""
    for k, inside in enumerate(frames):
        assert len(inside) == per_decision - 1
        times = [worlds[k].time_s, *(w.time_s for w in inside), worlds[k + 1].time_s]
        assert np.allclose(np.diff(times), dt_s)
        assert all(w.step == k for w in inside)
        path = [worlds[k], *inside, worlds[k + 1]]
        moved = [
            np.linalg.norm(b.vehicles.position_m[0] - a.vehicles.position_m[0])
            for a, b in itertools.pairwise(path)
        ]
        assert all(m > 0 for m in moved), "every physics step moves the ego"


@pytest.mark.parametrize("engine", [Engine.FAST, Engine.STOCK])
def test_highway_substeps_change_nothing_and_are_the_physics_steps(engine):
    scenario = with_engine(load_scenario("highway"), engine)
    with make_backend(scenario) as backend:
        plain, none = _drive(backend, 21, ACTIONS, substeps=False)
        worlds, frames = _drive(backend, 21, ACTIONS, substeps=True)
    assert all(f == () for f in none)
    _same(plain, worlds)
    road = scenario.road
    _check_frames(worlds, frames, road.simulation_hz // road.decision_hz, 1 / road.simulation_hz)
    last = frames[-1][-1].vehicles
    assert (last.id >= 0).all(), "no vehicle arrives mid-decision on highway: every one keeps its id"


def test_a_clone_does_not_record_and_the_original_still_does():
    with make_backend(load_scenario("highway")) as backend:
        backend.record_substeps(True)
        backend.reset(4)
        twin = backend.clone()
        assert twin.step(MetaAction.IDLE).substeps == ()
        alone = backend.step(MetaAction.IDLE)
        assert len(alone.substeps) == 4


def test_sumo_substeps_change_nothing_and_are_the_sumo_steps(sumo_scenario_file):
    scenario = load_scenario(sumo_scenario_file())
    actions = [MetaAction.FASTER, MetaAction.LANE_RIGHT, MetaAction.IDLE]
    with make_backend(scenario) as backend:
        plain, _ = _drive(backend, 3, actions, substeps=False)
        worlds, frames = _drive(backend, 3, actions, substeps=True)
    _same(plain, worlds)
    _check_frames(worlds, frames, scenario.sumo.steps_per_decision, scenario.sumo.step_length_s)
