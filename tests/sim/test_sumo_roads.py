"""Routes and right of way in the SUMO World, on the shipped on-ramp and intersection networks.

Real netconvert, real libsumo: the networks are built from the scenarios' plain XML (cached by
content), the episodes are short real ones.
"""

from __future__ import annotations

import itertools
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml

from drive_il.experts.expert import Expert
from drive_il.policies.autopilot import Autopilot
from drive_il.rollout.episode import run_episode
from drive_il.scenarios import load_scenario, resolve_scenario_path
from drive_il.sim.actions import MetaAction
from drive_il.sim.factory import make_backend
from drive_il.sim.sumo_ego import MetaTargets
from drive_il.sim.sumo_net import network_file, read_network, sumo_binary, sumo_env
from drive_il.sim.sumo_routes import carried_lane_index, route_lanes


@pytest.fixture(scope="module")
def onramp():
    return load_scenario("sumo-onramp")


@pytest.fixture(scope="module")
def plain_onramp(onramp):
    """The on-ramp network without junction-internal lanes: routes go edge to edge (B and C skipped)."""
    return onramp.model_copy(update={"sumo": onramp.sumo.model_copy(update={"internal_lanes": False})})


@pytest.fixture(scope="module")
def intersection():
    return load_scenario("sumo-intersection")


def _keys(world_or_network, lanes) -> list[str]:
    return [world_or_network.lanes[i].key for i in lanes]


def _check_routes(world) -> None:
    """Every route starts at the lane its vehicle steers to and goes on lane by lane along the network:
    to a successor, or (where the lane has no connection onward) to a successor of a sibling lane."""
    v = world.vehicles
    assert len(world.routes) == len(v)
    for row, route in enumerate(world.routes):
        steer = v.target_lane_id[row] if v.target_lane_id[row] >= 0 else v.lane_id[row]
        assert route[0] == steer, row
        for here, there in itertools.pairwise(route):
            lane = world.lanes[here]
            siblings = [other for other in world.lanes if other.segment == lane.segment]
            assert there in lane.successor_ids or any(there in s.successor_ids for s in siblings), route


def test_onramp_network_routes_follow_connections_and_best_lanes(plain_onramp):
    network = read_network(network_file(plain_onramp.sumo))
    ids = network.lane_ids
    ramp = ("ramp", "BC", "CD")
    # The ramp feeds the acceleration lane, which ends: the route goes on via its neighbour's connection.
    assert _keys(network, route_lanes(network, ids["ramp_0"], ramp, 0)) == ["ramp_0", "BC_0", "CD_0"]
    assert _keys(network, route_lanes(network, ids["AB_2"], ("AB", "BC", "CD"), 0)) == [
        "AB_2",
        "BC_3",
        "CD_2",
    ]
    assert route_lanes(network, ids["ramp_0"], ("AB", "BC", "CD"), 0) == (ids["ramp_0"],), "off its route"
    assert route_lanes(network, ids["CD_1"], ramp, 2) == (ids["CD_1"],), "the route's last edge"
    assert {network.lanes[i].priority for i in network.edge_lanes["ramp"]} == {1}
    assert {network.lanes[i].priority for i in network.edge_lanes["AB"]} == {3}
    # A ramp's only lane carries onto the acceleration lane (index 3), not onto the leftmost lane (0).
    assert carried_lane_index(network, ids["ramp_0"], 0, ids["BC_0"]) == 3
    assert carried_lane_index(network, ids["AB_1"], 0, ids["BC_2"]) == 0, "the target lane's own successor"
    assert carried_lane_index(network, ids["BC_0"], 3, ids["CD_0"]) == 2, "no connection: shifted, clipped"


def test_the_shipped_onramp_crosses_its_junctions_on_internal_lanes(onramp):
    network = read_network(network_file(onramp.sumo))
    route = _keys(network, route_lanes(network, network.lane_ids["ramp_0"], ("ramp", "BC", "CD"), 0))
    assert route[0] == "ramp_0" and route[-1] == "CD_0", route
    assert route[1].startswith(":B") and "BC_0" in route and any(k.startswith(":C") for k in route), route


def test_onramp_world_ego_on_the_ramp_routes_and_its_target_lane_after_the_merge(plain_onramp):
    onramp = plain_onramp
    with make_backend(onramp) as backend:
        world = backend.reset(200000)
        assert world.lanes[world.vehicles.lane_id[0]].key == "ramp_0"
        assert _keys(world, world.routes[0]) == ["ramp_0", "BC_0", "CD_0"]
        _check_routes(world)
        assert max(len(r) for r in world.routes) >= 3
        expert = Expert.for_scenario(onramp)  # IDLE alone would run into a slower car on the ramp
        for _ in range(30):
            world = backend.step(expert.choose(world).action).world
            if world.lanes[world.vehicles.lane_id[0]].segment == "BC":
                break
        v = world.vehicles
        assert world.lanes[v.lane_id[0]].key == "BC_0"
        # The regression of issue 14: the ramp's lane index 0 used to become the main road's leftmost lane.
        assert world.lanes[v.target_lane_id[0]].key == "BC_0"
        assert _keys(world, world.routes[0]) == ["BC_0", "CD_0"]
        world = backend.step(MetaAction.IDLE).world
        assert (
            world.lanes[world.vehicles.lane_id[0]].key == "BC_0"
            and abs(world.vehicles.lateral_offset_m[0]) < 1
        )
        _check_routes(world)


def test_intersection_priorities_and_routes_across_the_junction_on_internal_lanes(intersection):
    with make_backend(intersection) as backend:
        world = backend.reset(200000)
        by_key = {lane.key: lane for lane in world.lanes}
        assert by_key["NC_0"].priority < by_key["WC_0"].priority == by_key["EC_1"].priority == 3
        assert [world.lanes[i].segment[0] for i in world.routes[0]] == ["W", ":", "C"]
        for lane in world.lanes:  # with internal lanes every successor starts where its lane ends
            for following in lane.successor_ids:
                gap = world.lanes[following].centerline_m[0] - lane.centerline_m[-1]
                assert np.hypot(*gap) < 1.0, (lane.key, world.lanes[following].key)
        expert, segments = Expert.for_scenario(intersection), []
        for _ in range(30):
            _check_routes(world)
            segments.append(world.lanes[world.vehicles.lane_id[0]].segment)
            minor = [r for r in world.routes if r and world.lanes[r[0]].segment in ("NC", "SC")]
            assert all(len(r) == 3 and world.lanes[r[1]].priority < 3 for r in minor), "minor links yield"
            result = backend.step(expert.choose(world).action)
            world = result.world
            if result.done:
                break
        # the ego crossed the junction on one of its internal lanes (no jump from WC to CE)
        assert segments[0] == "WC" and any(s.startswith(":") for s in segments), segments
        assert segments[-1] == "CE", segments


@pytest.mark.parametrize("name", ["sumo-onramp", "sumo-intersection"])
def test_a_short_real_episode_of_the_expert_and_of_sumos_driver(name):
    scenario = load_scenario(name)
    for policy in (Expert.for_scenario(scenario), Autopilot()):
        record = run_episode(make_backend(scenario), scenario, policy, 200001)
        assert record.outcome.value in ("time_limit", "collision", "task_end"), record.outcome
        assert record.steps >= 5


def test_same_seed_same_worlds_routes_included(onramp):
    def drive() -> list:
        with make_backend(onramp) as backend:
            worlds = [backend.reset(200002)]
            worlds += [backend.step(a).world for a in (MetaAction.FASTER, MetaAction.IDLE, MetaAction.IDLE)]
        return worlds

    first, second = drive(), drive()
    assert all(a.same_as(b) == (True, "") for a, b in zip(first, second, strict=True))
    assert all(a.routes for a in first)


def _with_internal_lanes(scenario, folder: Path) -> Path:
    """The scenario's junction built by hand as a .net.xml (netconvert's defaults keep internal lanes)."""
    s = scenario.sumo
    command = [sumo_binary("netconvert"), "--node-files", s.network, "--edge-files", s.edges,
               "--no-turnarounds", "true", "--output-file", str(folder / "junction.net.xml"), "--no-warnings", "true"]  # fmt: skip
    subprocess.run(command, check=True, capture_output=True, env=sumo_env())
    shutil.copy(s.routes[0], folder / "junction.rou.xml")
    doc = yaml.safe_load(resolve_scenario_path(scenario.name).read_text())
    doc["sumo"].update(
        network="junction.net.xml", routes=["junction.rou.xml"], cache_dir=str(folder / "cache")
    )
    for key in ("edges", "connections", "internal_lanes"):
        doc["sumo"].pop(key, None)
    path = folder / "junction.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def test_a_ready_net_file_with_internal_lanes_gives_them_as_world_lanes(intersection, tmp_path):
    scenario = load_scenario(_with_internal_lanes(intersection, tmp_path))
    network = read_network(Path(scenario.sumo.network))
    ids = network.lane_ids
    route = route_lanes(network, ids["WC_0"], ("WC", "CE"), 0)
    assert [network.lanes[i].segment[0] for i in route] == ["W", ":", "C"]
    assert network.is_internal(route[1]) and route[1] in network.lanes[ids["WC_0"]].successor_ids
    assert route[2] in network.lanes[route[1]].successor_ids
    from_minor = {network.lanes[i].priority for i in _vias(network, ("NC", "SC"))}
    assert max(from_minor) < network.lanes[route[1]].priority == 3, "the minor road's links yield"


def _vias(network, edges) -> set[int]:
    """The internal lanes the normal lanes of ``edges`` lead into."""
    return {
        nxt
        for edge in edges
        for lane in network.edge_lanes[edge]
        for nxt, _ in network.links[lane]
        if network.is_internal(nxt)
    }


def test_inside_a_junction_a_lane_action_keeps_the_target():
    targets = MetaTargets(lane_index=1, speed_index=0, speeds_mps=(5.0, 10.0))
    targets.apply(MetaAction.LANE_LEFT, lanes=None)
    targets.apply(MetaAction.FASTER, lanes=None)
    assert (targets.lane_index, targets.speed_index) == (1, 1)
    targets.apply(MetaAction.LANE_LEFT, lanes=2)
    assert targets.lane_index == 0


@pytest.mark.parametrize("seed", [200196, 200337])
def test_the_expert_no_longer_collides_on_the_onramp_seeds_it_did(onramp, seed):
    """Validation seeds where the expert collided before the fixes: 200196 a car beside the lane the ego
    left jumped into it mid-change (``expert.instant_lane_changes``), 200337 a car jumped ~10 m ahead across
    junction C onto the ego (``internal_lanes``)."""
    record = run_episode(make_backend(onramp), onramp, Expert.for_scenario(onramp), seed)
    assert record.outcome.value == "time_limit", (record.outcome, record.events[-3:])
