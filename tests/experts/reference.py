"""Stored planner calls and the plans they gave, so that no change to the planner goes unnoticed.

Each case is one ``Planner.plan`` call the expert made while driving a shipped scenario: the World
it saw, the keyword arguments, and every field of the Plan (:meth:`Plan.arrays`). The worlds are
stored, not re-simulated, so the reference does not move when the simulator does. The file is
gzipped JSON; floats are written as Python's shortest repr, which reads back to the same bits.

Regenerate (only when a change to the expert is meant to change its plans, and say so in the commit):

    python -m tests.experts.reference
"""

from __future__ import annotations

import gzip
import json
from dataclasses import fields
from pathlib import Path

import numpy as np

from drive_il.experts.expert import Expert
from drive_il.experts.planner import Planner
from drive_il.sim.world import IDMParameters, Lane, VehicleStates, World

PATH = Path(__file__).with_name("planner_reference.json.gz")
EPISODES = {"highway": 1, "merge": 1, "roundabout": 1, "highway-continuous": 1}
"""Evaluation seeds driven per scenario."""
EVERY = 2
"""Keep every this-many-th planner call (a small file that still covers each scenario's situations)."""


def planner_for(scenario_name: str) -> Planner:
    """The straight-frame planner with the scenario's settings: what the reference stores, also for
    a scenario that now plans in the paths frame (``expert.frame: paths``, the roundabout)."""
    from drive_il.scenarios import load_scenario

    scenario = load_scenario(scenario_name)
    return Planner(config=scenario.expert, decision_dt_s=1.0 / scenario.timing.decision_hz)


def _encode(value):
    if isinstance(value, np.ndarray):
        return {"dtype": value.dtype.str, "shape": list(value.shape), "data": value.ravel().tolist()}
    if isinstance(value, dict):
        return {k: _encode(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_encode(v) for v in value]
    return value.item() if isinstance(value, np.generic) else value


def _decode(value):
    if isinstance(value, dict) and value.keys() == {"dtype", "shape", "data"}:
        return np.array(value["data"], dtype=np.dtype(value["dtype"])).reshape(value["shape"])
    if isinstance(value, dict):
        return {k: _decode(v) for k, v in value.items()}
    return [_decode(v) for v in value] if isinstance(value, list) else value


def _lane(lane: dict) -> Lane:
    return Lane(**{**lane, "successor_ids": tuple(lane["successor_ids"])})


def _world(world: dict, lanes: tuple[Lane, ...]) -> World:
    arrays = world["vehicles"]
    idm = IDMParameters(**{k.removeprefix("idm."): v for k, v in arrays.items() if k.startswith("idm.")})
    vehicles = VehicleStates(**{k: v for k, v in arrays.items() if not k.startswith("idm.")}, idm=idm)
    return World(time_s=world["time_s"], step=world["step"], vehicles=vehicles, lanes=lanes)


def load_cases() -> list[tuple[str, World, dict, dict[str, np.ndarray]]]:
    """``(scenario name, world, plan keyword arguments, expected Plan.arrays())`` of every stored call."""
    with gzip.open(PATH, "rt") as f:
        data = _decode(json.load(f))
    roads = {key: tuple(_lane(lane) for lane in lanes) for key, lanes in data["roads"].items()}
    return [
        (case["scenario"], _world(case["world"], roads[case["road"]]), case["kwargs"], case["plan"])
        for case in data["cases"]
    ]


def record() -> None:
    """Drive the scenarios with the expert and store every ``EVERY``-th planner call and its plan."""
    from drive_il.rollout.episode import run_episode
    from drive_il.scenarios import load_scenario
    from drive_il.sim.factory import make_backend

    roads, cases = {}, []
    for name, episodes in EPISODES.items():
        scenario = load_scenario(name)
        expert = Expert.for_scenario(scenario)
        expert.planner = planner_for(name)  # the straight frame, whatever the scenario plans in
        plan, calls = expert.planner.plan, []

        def recorded(world, *, _plan=plan, _calls=calls, **kwargs):
            result = _plan(world, **kwargs)
            _calls.append((world, kwargs, result))
            return result

        expert.planner.plan = recorded
        with make_backend(scenario) as backend:
            for seed in scenario.seeds.eval.seeds(episodes):
                del calls[:]
                run_episode(backend, scenario, expert, int(seed))
                road = f"{name}/{seed}"
                roads[road] = [
                    {f.name: getattr(lane, f.name) for f in fields(lane)} for lane in calls[0][0].lanes
                ]
                for world, kwargs, result in calls[::EVERY]:
                    cases.append(
                        {
                            "scenario": name,
                            "road": road,
                            "world": {
                                "time_s": world.time_s,
                                "step": world.step,
                                "vehicles": world.vehicles.arrays(),
                            },
                            "kwargs": {k: v for k, v in kwargs.items() if v is not None},
                            "plan": result.arrays(),
                        }
                    )
    with gzip.open(PATH, "wt") as f:
        json.dump(_encode({"roads": roads, "cases": cases}), f)
    print(f"{len(cases)} planner calls -> {PATH} ({PATH.stat().st_size / 1e3:.0f} kB)")


if __name__ == "__main__":
    record()
