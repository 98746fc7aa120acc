"""The SUMO backend on real libsumo: a 600 m two-lane road built from plain XML in a temporary folder."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from drive_il.errors import BackendError, ConfigError
from drive_il.experts.expert import Expert
from drive_il.policies.autopilot import Autopilot
from drive_il.recording.replay import replay
from drive_il.recording.writer import LogWriter
from drive_il.rollout.episode import Recording, run_episode
from drive_il.scenarios import load_scenario
from drive_il.sensors import make_sensor
from drive_il.sim.actions import ContinuousAction, MetaAction
from drive_il.sim.backend import EgoDriver, EventKind
from drive_il.sim.factory import make_backend

BLOCKER = """<vehicle id="blocker" type="car" route="main" depart="0" departLane="0" departPos="120">
    <stop lane="AB_0" endPos="125" duration="1000"/></vehicle>"""


@pytest.fixture
def tiny(sumo_scenario_file):
    return load_scenario(sumo_scenario_file())


def _drive(scenario, seed: int, actions) -> list:
    with make_backend(scenario) as backend:
        worlds = [backend.reset(seed)]
        for action in actions:
            worlds.append(backend.step(action).world)
    return worlds


def test_reset_and_step_give_a_consistent_world(tiny):
    with make_backend(tiny) as backend:
        world = backend.reset(1)
        assert backend.version.startswith("SUMO 1.28")
        v = world.vehicles
        lane = world.lanes[v.lane_id[0]]
        assert world.time_s == 0 and lane.segment == "AB" and lane.index_in_segment == 0  # SUMO lane 1: left
        assert abs(v.lateral_offset_m[0]) < 0.1 and v.on_road[0]
        ab0 = next(lane for lane in world.lanes if lane.key == "AB_0")
        assert [world.lanes[i].key for i in ab0.successor_ids] == ["BC_0"]
        others = np.arange(len(v)) > 0
        assert np.all(np.isfinite(v.idm.desired_speed_mps[others])) and np.isnan(v.idm.desired_speed_mps[0])
        result = backend.step(MetaAction.IDLE)
        assert result.world.time_s == pytest.approx(1.0) and not result.done
        frame = backend.render()
        assert frame.ndim == 3 and frame.dtype == np.uint8


def test_same_seed_same_episode_bit_for_bit(tiny):
    actions = [MetaAction.FASTER, MetaAction.LANE_RIGHT, MetaAction.IDLE, MetaAction.SLOWER]
    first, second = _drive(tiny, 3, actions), _drive(tiny, 3, actions)
    for a, b in zip(first, second, strict=True):
        assert a.same_as(b) == (True, "")
    other = _drive(tiny, 4, actions)
    assert not all(a.same_as(b)[0] for a, b in zip(first, other, strict=True))


def test_meta_actions_change_lane_and_speed(tiny):
    with make_backend(tiny) as backend:
        backend.reset(1)
        world = backend.step(MetaAction.LANE_RIGHT).world
        world = backend.step(MetaAction.FASTER).world
        v = world.vehicles
        assert (
            world.lanes[v.lane_id[0]].index_in_segment == 1
        )  # LANE_RIGHT raises the index, as in highway-env
        assert world.lanes[v.target_lane_id[0]].index_in_segment == 1
        assert v.target_speed_mps[0] == 25


def test_continuous_steering_moves_the_ego_sideways(sumo_scenario_file):
    scenario = load_scenario(sumo_scenario_file(space="continuous"))
    with make_backend(scenario) as backend:
        start = backend.reset(1).vehicles
        result = backend.step(ContinuousAction(acceleration_mps2=1.0, steering_rad=0.02))
        v = result.world.vehicles
        assert v.lateral_offset_m[0] > 0.3, "positive steering turns towards +y: the right in the World frame"
        assert v.speed_mps[0] > start.speed_mps[0]
        assert result.executed == ContinuousAction(1.0, 0.02)


def test_driving_into_a_stopped_car_is_a_collision(sumo_scenario_file):
    scenario = load_scenario(
        sumo_scenario_file(demand=BLOCKER, space="continuous", depart_lane="0", depart_speed="10")
    )
    with make_backend(scenario) as backend:
        backend.reset(0)
        for _ in range(6):
            result = backend.step(ContinuousAction(acceleration_mps2=2.0, steering_rad=0.0))
            if result.done:
                break
        kinds = [e.kind for e in result.events]
        assert EventKind.COLLISION in kinds and result.done and result.world.vehicles.crashed[0]
        assert "blocker" in next(e.detail for e in result.events if e.kind is EventKind.COLLISION)


def test_sumo_drives_the_ego_natively(tiny):
    with make_backend(tiny) as backend:
        backend.reset(2, ego_driver=EgoDriver.NATIVE)
        result = backend.step(None)
        assert isinstance(result.executed, ContinuousAction)
        assert np.isfinite(result.world.vehicles.idm.desired_speed_mps[0])


def test_clone_is_a_snapshot_that_leaves_the_original_untouched(tiny):
    actions = [MetaAction.IDLE, MetaAction.FASTER, MetaAction.IDLE]
    reference = _drive(tiny, 5, actions)
    with make_backend(tiny) as backend:
        backend.reset(5)
        backend.step(actions[0])
        twin = backend.clone()
        twin.step(MetaAction.LANE_RIGHT)
        twin.step(MetaAction.SLOWER)
        worlds = [backend.step(a).world for a in actions[1:]]
        for world, expected in zip(worlds, reference[2:], strict=True):
            assert world.same_as(expected) == (True, "")


def test_the_expert_drives_without_touching_sumo(tiny):
    expert = Expert.for_scenario(tiny)
    record = run_episode(make_backend(tiny), tiny, expert, 7)
    assert record.steps == 6 and record.outcome.value in ("time_limit", "collision")


def test_a_recorded_episode_replays_bit_for_bit(tiny, tmp_path):
    path = tmp_path / "sumo.mcap"
    expert = Expert.for_scenario(tiny)
    with (
        make_backend(tiny) as backend,
        LogWriter(
            path, scenario=tiny, sensor_spec=make_sensor(tiny.sensor).spec, backend_version=backend.version
        ) as log,
    ):
        run_episode(backend, tiny, expert, 11, recording=Recording(log=log, labeler=expert))
        run_episode(backend, tiny, Autopilot(), 12, recording=Recording(log=log, labeler=expert))
    for episode in (0, 1):
        assert replay(path, episode=episode, verify=True).divergence is None


@pytest.mark.parametrize(
    ("change", "expected"),
    [
        (lambda d: d["sumo"].update(routes=["nope.rou.xml"]), "sumo.routes.0: no such file: "),
        (lambda d: Path(d["_dir"], "road.edg.xml").write_text("<edges><edge"), "sumo.edges: "),
        (
            lambda d: d["sumo"]["ego"].update(route=["AB", "XY"]),
            "sumo.ego.route: edges not in the network: XY",
        ),
        (lambda d: d["sumo"]["ego"].update(vtype="bus"), "sumo.ego.vtype: vType 'bus' is defined in none"),
        (lambda d: d.pop("sumo"), "sumo: required when backend is sumo"),
    ],
)
def test_bad_files_are_one_line_problems(tmp_path, sumo_scenario_file, change, expected):
    path = sumo_scenario_file()
    doc = yaml.safe_load(path.read_text())
    doc["_dir"] = str(tmp_path)
    change(doc)
    doc.pop("_dir")
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    lines = str(info.value).splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{path}: ") and expected in lines[0], lines


def test_a_network_netconvert_rejects_is_a_backend_error(tmp_path, sumo_scenario_file):
    scenario = load_scenario(sumo_scenario_file())
    Path(tmp_path, "road.edg.xml").write_text('<edges><edge id="AB" from="A" to="Z" numLanes="2"/></edges>')
    with pytest.raises(BackendError, match=r"netconvert failed on road\.nod\.xml"):
        make_backend(scenario)
