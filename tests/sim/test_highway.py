"""The highway-env backend, on the real highway-env."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from drive_il.scenarios import load_scenario
from drive_il.sim.actions import ContinuousAction, MetaAction
from drive_il.sim.backend import EgoDriver, EventKind
from drive_il.sim.factory import make_backend
from drive_il.sim.world import EGO_INDEX


@pytest.fixture(scope="module")
def highway():
    backend = make_backend(load_scenario("highway"))
    yield backend
    backend.close()


def _drive(backend, seed: int, actions) -> list:
    worlds = [backend.reset(seed)]
    for action in actions:
        result = backend.step(action)
        worlds.append(result.world)
        if result.done:
            break
    return worlds


ACTIONS = [MetaAction.IDLE, MetaAction.SLOWER, MetaAction.IDLE, MetaAction.LANE_RIGHT, MetaAction.FASTER] * 3


def test_world_is_typed_and_complete(highway):
    world = highway.reset(3)
    v = world.vehicles
    assert len(v) == 21, "the ego and 20 others"
    assert v.position_m.shape == (21, 2) and v.position_m.dtype == np.float64
    assert len(set(v.id.tolist())) == 21 and v.id[EGO_INDEX] == 0
    assert len(world.lanes) == 3 and all(lane.centerline_m.shape[1] == 2 for lane in world.lanes)
    assert (v.lane_id >= 0).all() and (v.lane_id < 3).all()
    assert np.all(np.abs(v.lateral_offset_m) < 2.5)
    assert np.isnan(v.idm.delta[EGO_INDEX]), "a policy-driven ego has no IDM parameters"
    assert np.isfinite(v.idm.delta[1:]).all() and np.isfinite(v.target_speed_mps[1:]).all()
    assert all(lane.speed_limit_mps == 30 for lane in world.lanes)


def test_same_seed_same_worlds_bit_for_bit(highway):
    first = _drive(highway, 11, ACTIONS)
    second = _drive(make_backend(load_scenario("highway")), 11, ACTIONS)
    assert len(first) == len(second) > 5
    for a, b in zip(first, second, strict=True):
        equal, field = a.same_as(b)
        assert equal, field


def test_other_seed_other_world(highway):
    a, b = highway.reset(1), highway.reset(2)
    assert not a.same_as(b)[0]


def test_clone_is_independent_and_exact(highway):
    highway.reset(5)
    highway.step(MetaAction.IDLE)
    twin = highway.clone()
    before = highway.world()
    twin_result = twin.step(MetaAction.FASTER)
    assert highway.world().same_as(before)[0], "stepping the clone leaves the original untouched"
    result = highway.step(MetaAction.FASTER)
    assert result.world.same_as(twin_result.world)[0], "the clone is an exact model"


def test_collision_is_a_terminal_event(highway):
    highway.reset(1)
    for _ in range(30):
        result = highway.step(MetaAction.FASTER)
        if result.done:
            break
    kinds = [e.kind for e in result.events]
    assert result.done and EventKind.COLLISION in kinds
    assert result.world.vehicles.crashed[EGO_INDEX]
    with pytest.raises(RuntimeError):
        highway.step(MetaAction.IDLE)


def test_native_autopilot_reaches_the_time_limit():
    scenario = load_scenario("highway")
    backend = make_backend(scenario)
    world = backend.reset(100000, ego_driver=EgoDriver.NATIVE)
    assert np.isfinite(world.vehicles.idm.delta[EGO_INDEX]), "IDM drives the ego"
    steps = 0
    while True:
        result = backend.step(None)
        steps += 1
        assert isinstance(result.executed, ContinuousAction)
        if result.done:
            break
    assert steps == scenario.road.decisions_per_episode
    assert [e.kind for e in result.events] == [EventKind.TIME_LIMIT]
    assert result.world.time_s == pytest.approx(scenario.road.duration_s)
    with pytest.raises(TypeError):
        backend.reset(1, ego_driver=EgoDriver.NATIVE)
        backend.step(MetaAction.IDLE)


def test_wrong_action_type_is_refused(highway):
    highway.reset(0)
    with pytest.raises(TypeError):
        highway.step(ContinuousAction(0.0, 0.0))


def test_continuous_control_and_offroad():
    backend = make_backend(load_scenario("highway-continuous"))
    world = backend.reset(0)
    speed0 = world.vehicles.speed_mps[EGO_INDEX]
    result = backend.step(ContinuousAction(acceleration_mps2=3.0, steering_rad=0.0))
    assert result.executed == ContinuousAction(3.0, 0.0)
    assert result.world.vehicles.speed_mps[EGO_INDEX] > speed0
    events = []
    for _ in range(40):
        result = backend.step(ContinuousAction(acceleration_mps2=0.0, steering_rad=0.3))
        events += [e.kind for e in result.events]
        if result.done:
            break
    assert EventKind.OFFROAD in events


def test_out_of_range_continuous_action_is_clipped():
    backend = make_backend(load_scenario("highway-continuous"))
    backend.reset(0)
    result = backend.step(ContinuousAction(acceleration_mps2=50.0, steering_rad=-9.0))
    assert result.executed == ContinuousAction(5.0, -0.3)


@pytest.mark.parametrize("name", ["merge", "roundabout", "highway-dense"])
def test_other_scenarios_run(name: str):
    scenario = load_scenario(name)
    backend = make_backend(scenario)
    world = backend.reset(scenario.seeds.eval.start)
    assert len(world.lanes) >= 2 and len(world.vehicles) >= 2
    result = backend.step(MetaAction.IDLE)
    assert result.world.step == 1
    assert result.world.time_s == pytest.approx(1.0 / scenario.road.decision_hz)


def test_render_returns_rgb(highway):
    highway.reset(0)
    frame = highway.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8


def test_routes_follow_the_road_network_and_priorities_come_from_the_lanes():
    """A roundabout vehicle's route runs through successor lanes, ego included; straight roads have one lane each."""
    scenario = load_scenario("roundabout")
    with make_backend(scenario) as backend:
        world = backend.reset(seed=1)
        assert len(world.routes) == len(world.vehicles)
        for row, route in enumerate(world.routes):
            steers_to = world.vehicles.target_lane_id[row]
            assert route[0] == (steers_to if steers_to >= 0 else world.vehicles.lane_id[row])
            for here, there in itertools.pairwise(route):
                # the next road of highway-env's graph: a successor, or a ring an entry lane joins part-way
                assert world.lanes[here].segment.split("->")[1] == world.lanes[there].segment.split("->")[0]
        assert max(len(r) for r in world.routes) >= 3
        assert all(isinstance(lane.priority, int) for lane in world.lanes)
        # A clone reports the same routes: they are read from the simulator, not kept aside
        assert backend.clone().world().routes == world.routes


def test_a_world_refuses_routes_that_do_not_fit(highway):
    import dataclasses

    world = highway.reset(seed=0)
    with pytest.raises(ValueError, match="one per vehicle"):
        dataclasses.replace(world, routes=((0,),))
    with pytest.raises(ValueError, match="must index lanes"):
        dataclasses.replace(world, routes=tuple((len(world.lanes),) for _ in range(len(world.vehicles))))


def test_rendering_without_a_desktop_session_prints_nothing(tmp_path):
    """No "XDG_RUNTIME_DIR is invalid" lines from SDL where no session exists (CI, nohup)."""
    import os
    import subprocess
    import sys

    script = (
        "from drive_il.scenarios import load_scenario\n"
        "from drive_il.sim.factory import make_backend\n"
        "with make_backend(load_scenario('highway')) as b:\n"
        "    b.reset(seed=0)\n"
        "    assert b.render().ndim == 3\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "XDG_RUNTIME_DIR"}
    done = subprocess.run(
        [sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    assert "XDG_RUNTIME_DIR" not in done.stderr + done.stdout


def test_an_intersection_episode_leaves_other_scenarios_alone():
    """highway-env's intersection sets IDM class attributes at reset; a highway episode after it is unchanged."""
    highway = load_scenario("highway")
    with make_backend(highway) as backend:
        before = [backend.reset(seed=3)] + [backend.step(MetaAction.IDLE).world for _ in range(5)]
    with make_backend(load_scenario("intersection")) as other:
        other.reset(seed=0)
    with make_backend(highway) as backend:
        after = [backend.reset(seed=3)] + [backend.step(MetaAction.IDLE).world for _ in range(5)]
    assert all(a.same_as(b)[0] for a, b in zip(before, after, strict=True))
