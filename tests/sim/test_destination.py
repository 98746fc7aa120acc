"""The ego's destination on real highway-env roads: checked, planned at reset, and measured on real episodes."""

from __future__ import annotations

from pathlib import Path

import pytest

from drive_il.errors import ConfigError
from drive_il.policies.registry import policy_factory
from drive_il.rollout.runner import run_episodes
from drive_il.scenarios import SCENARIO_DIR, load_scenario
from drive_il.sim.actions import MetaAction
from drive_il.sim.backend import EventKind
from drive_il.sim.factory import make_backend
from drive_il.sim.route_lanes import route_segments

EXIT = SCENARIO_DIR / "exit.yaml"


def _variant(tmp_path: Path, old: str, new: str) -> Path:
    path = tmp_path / "variant.yaml"
    text = EXIT.read_text()
    assert old in text
    path.write_text(text.replace(old, new))
    return path


def test_an_unknown_destination_is_one_line_naming_the_field(tmp_path):
    path = _variant(tmp_path, "ego_destination: exit", "ego_destination: nowhere")
    with pytest.raises(ConfigError) as raised:
        load_scenario(path)
    (line,) = str(raised.value).splitlines()
    assert line.startswith(f"{path}: road.ego_destination: exit-v1: no node 'nowhere' in the road network")
    assert "exit" in line.split("its nodes:")[1], "it names the nodes there are"


def test_a_destination_needs_meta_actions(tmp_path):
    path = _variant(
        tmp_path, "  space: discrete_meta\n  target_speeds_mps: [10, 15, 20, 25, 30]", "  space: continuous"
    )
    with pytest.raises(ConfigError) as raised:
        load_scenario(path)
    assert str(raised.value) == f"{path}: road.ego_destination: needs action.space: discrete_meta"


@pytest.mark.parametrize(
    ("name", "segments"),
    [("exit", ("0->1", "1->2", "2->exit")), ("onramp", ("j->k", "k->b", "b->c", "c->d"))],
)
def test_the_route_is_planned_at_reset(name, segments):
    scenario = load_scenario(name)
    with make_backend(scenario) as backend:
        world = backend.reset(scenario.seeds.validation.start)
    assert route_segments(world.routes[0], world.lanes) == segments


def test_driving_on_past_the_exit_is_off_route_and_the_exit_lane_is_the_destination():
    scenario = load_scenario("exit")
    seed = scenario.seeds.validation.start
    with make_backend(scenario) as backend:
        backend.reset(seed)
        events = _drive(backend, lambda world: MetaAction.IDLE)  # the leftmost lane, which has no traffic
    kinds = [e.kind for e in events]
    assert EventKind.OFF_ROUTE in kinds and EventKind.DESTINATION not in kinds
    assert EventKind.COLLISION not in kinds


def _drive(backend, policy) -> list:
    world, events = backend.world(), []
    while True:
        result = backend.step(policy(world))
        world = result.world
        events.extend(result.events)
        if result.done:
            return events


@pytest.mark.parametrize("name", ["exit", "onramp"])
def test_the_expert_takes_its_route_on_a_real_episode(name):
    scenario = load_scenario(name)
    (record,) = run_episodes(scenario, policy_factory("expert"), [scenario.seeds.validation.start])
    kinds = [e.kind for e in record.events]
    assert not record.collided
    assert EventKind.DESTINATION in kinds and EventKind.OFF_ROUTE not in kinds
