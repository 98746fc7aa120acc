"""The highway-env backend: the real highway-env environments behind the :class:`Backend` interface.

This module and its SUMO sibling are the only places that import a simulator.
It drives highway-env's *unwrapped* environment (no gymnasium wrappers, whose
checks cost time and break deep copies) and converts highway-env's vehicle
objects into :class:`~drive_il.sim.world.World` arrays once per decision.
"""

from __future__ import annotations

import contextlib
import copy
import math
import types
from importlib.metadata import version as _pkg_version

import gymnasium as gym
import highway_env  # noqa: F401  (registers the environments)
import numpy as np
from gymnasium.envs.registration import load_env_creator
from highway_env.vehicle.behavior import IDMVehicle
from highway_env.vehicle.controller import ControlledVehicle
from highway_env.vehicle.objects import RoadObject

from drive_il.config import ActionConfig, Engine, RoadConfig, Scenario
from drive_il.errors import BackendError
from drive_il.sim import highway_onramp  # noqa: F401  (registers drive-il's own environments)
from drive_il.sim.actions import Action, ActionSpace, ContinuousAction, MetaAction
from drive_il.sim.backend import Backend, EgoDriver, Event, EventKind, StepResult, check_action
from drive_il.sim.fast import accelerate
from drive_il.sim.highway_globals import restore_class_defaults
from drive_il.sim.highway_lane_keeping import register_env as _register_lane_keeping
from drive_il.sim.highway_lanes import KnownLanes
from drive_il.sim.highway_routes import check_destination, plan_ego_route
from drive_il.sim.highway_substeps import capturing, substep_time_s
from drive_il.sim.offscreen import ensure_runtime_dir
from drive_il.sim.route_lanes import RouteTracker
from drive_il.sim.world import IDMParameters, Lane, VehicleStates, World

_ID_ATTR = "_drive_il_id"
_NEXT_ID_ATTR = "_drive_il_next_id"

_register_lane_keeping()
_OWN_ENVS = "drive_il.sim."  # entry points of drive-il's own environments (lane keeping, the on-ramp)

# Scenario override -> highway-env config key. An override is allowed only if the env has the key.
_OVERRIDES = {"lanes": "lanes_count", "vehicles": "vehicles_count", "density": "vehicles_density"}


def highway_env_ids() -> list[str]:
    """Single-ego highway-env environment ids, and drive-il's own built from highway-env's classes."""
    return sorted(
        env_id
        for env_id, spec in gym.envs.registry.items()
        if isinstance(spec.entry_point, str)
        and spec.entry_point.startswith(("highway_env.", _OWN_ENVS))
        and "multi-agent" not in env_id
    )


def check_road(road: RoadConfig, *, destination: bool = True) -> list[tuple[str, str]]:
    """Problems (field, message) with a road section that only highway-env can judge.

    ``destination``: also build and reset a throwaway environment to check ``road.ego_destination``
    (the scenario check does; a backend need not, since every reset plans the route and fails the same way).
    """
    ids = highway_env_ids()
    if road.env_id not in ids:
        import difflib

        close = difflib.get_close_matches(road.env_id, ids, n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        return [("road.env_id", f"unknown highway-env environment {road.env_id!r}{hint}")]
    defaults = load_env_creator(gym.spec(road.env_id).entry_point).default_config()
    problems = [
        (f"road.{name}", f"{road.env_id} has no {key!r} setting; remove this override")
        for name, key in _OVERRIDES.items()
        if getattr(road, name) is not None and key not in defaults
    ]
    if destination and road.ego_destination is not None and not problems:
        config = _env_config(road, ActionConfig(space=ActionSpace.DISCRETE_META), defaults)
        problems += check_destination(road.env_id, config, road.ego_destination)
    return problems


def _env_config(road: RoadConfig, action: ActionConfig, defaults: dict) -> dict:
    config: dict = {
        "simulation_frequency": road.simulation_hz,
        "policy_frequency": road.decision_hz,
        "duration": road.duration_s,
        # The env's own observation is unused (sensors read the World); keep it the cheapest there is:
        # one vehicle, one feature, no normalisation (pandas clipping cost 10 ms per reset).
        "observation": {
            "type": "Kinematics",
            "vehicles_count": 1,
            "features": ["presence"],
            "normalize": False,
            "clip": False,
        },
        "offscreen_rendering": True,
    }
    for name, key in _OVERRIDES.items():
        if getattr(road, name) is not None:
            config[key] = getattr(road, name)
    if action.space is ActionSpace.DISCRETE_META:
        config["action"] = {"type": "DiscreteMetaAction"}
        if action.target_speeds_mps is not None:
            config["action"]["target_speeds"] = list(action.target_speeds_mps)
    else:
        own = defaults.get("action", {})
        config["action"] = {
            "type": "ContinuousAction",
            "acceleration_range": list(action.acceleration_range_mps2),
            "steering_range": list(action.steering_range_rad),
            "longitudinal": action.longitudinal,
            # the vehicle model is the road's: lane keeping drives highway-env's dynamic bicycle
            "dynamical": bool(own.get("dynamical", False))
            if own.get("type") == "ContinuousAction"
            else False,
        }
    return config


def _to_unit(value: float, low: float, high: float) -> float:
    return float(np.clip(2.0 * (value - low) / (high - low) - 1.0, -1.0, 1.0))


def _from_unit(value: float, low: float, high: float) -> float:
    return low + (value + 1.0) * 0.5 * (high - low)


def _define_spaces_unobserved(env) -> None:
    """``define_spaces`` with the env's own observation made free: sensors read the World, and
    highway-env's Kinematics observation builds a pandas frame at every step and reset (a quarter
    of a step's time, and half a reset's, profiled on the default scenario). Every reset builds
    a new observation type here, before it first observes, so this replaces the method itself."""
    type(env).define_spaces(env)
    space = env.observation_space
    blank = np.zeros(space.shape, space.dtype)
    env.observation_type.observe = lambda: blank


class HighwayBackend(Backend):
    """highway-env, with the ego driven by a policy (either action space) or by IDM/MOBIL."""

    def __init__(self, scenario: Scenario) -> None:
        problems = check_road(scenario.road, destination=False)  # the scenario check built an env for it
        if problems:
            raise BackendError("; ".join(f"{f}: {m}" for f, m in problems))
        self._scenario = scenario
        try:
            defaults = load_env_creator(gym.spec(scenario.road.env_id).entry_point).default_config()
            self._env = gym.make(
                scenario.road.env_id,
                config=_env_config(scenario.road, scenario.action, defaults),
                render_mode="rgb_array",
            ).unwrapped
        except Exception as exc:  # highway-env raises bare exceptions on bad configs
            raise BackendError(f"highway-env could not build {scenario.road.env_id}: {exc}") from exc
        # bound to the env, so that deep copies (clones) rebind it to themselves
        self._env.define_spaces = types.MethodType(_define_spaces_unobserved, self._env)
        self._driver = EgoDriver.EXTERNAL
        self._step = 0
        self._lanes: tuple[Lane, ...] = ()
        self._lane_ids: dict[tuple, int] = {}
        self._known_lanes = KnownLanes()
        self._tracker: RouteTracker | None = None
        self._started = False
        self._substeps = False

    # ------------------------------------------------------------------ interface

    @property
    def action_space(self) -> ActionSpace:
        return self._scenario.action.space

    @property
    def decision_dt_s(self) -> float:
        return 1.0 / self._scenario.road.decision_hz

    @property
    def version(self) -> str:
        return f"highway-env {_pkg_version('highway-env')} ({self._scenario.road.engine.value} engine)"

    def reset(self, seed: int, *, ego_driver: EgoDriver = EgoDriver.EXTERNAL) -> World:
        restore_class_defaults()  # what another scenario's environment left on highway-env's classes
        self._env.reset(seed=int(seed))
        env = self._env
        setattr(env, _NEXT_ID_ATTR, 0)
        segments = plan_ego_route(env, self._scenario.road.ego_destination)
        if ego_driver is EgoDriver.NATIVE:
            self._make_ego_native()
        if self._scenario.road.engine is Engine.FAST:
            accelerate(env)
        self._driver = ego_driver
        self._tag(env.vehicle)
        for vehicle in env.road.vehicles:
            self._tag(vehicle)
        self._build_lanes()
        self._step = 0
        self._started = True
        world = self.world()
        self._tracker = RouteTracker.begin(self._lanes, segments, world, decision_dt_s=self.decision_dt_s)
        return world

    def step(self, action: Action | None) -> StepResult:
        if not self._started:
            raise RuntimeError("step() before reset()")
        check_action(self.action_space, action, self._driver)
        if self._driver is EgoDriver.NATIVE:
            gym_action = None
        elif isinstance(action, MetaAction):
            gym_action = int(action)
        else:
            a = self._scenario.action
            steering = _to_unit(action.steering_rad, *a.steering_range_rad)
            gym_action = np.array(
                [_to_unit(action.acceleration_mps2, *a.acceleration_range_mps2), steering]
                if a.longitudinal
                else [steering],
                dtype=np.float64,
            )
        frames: list[World] = []
        start_s, hz = float(self._env.time), self._scenario.road.simulation_hz

        def capture() -> None:  # read-only: untagged arrivals keep id -1 until the decision's world
            frames.append(self._world(substep_time_s(start_s, len(frames) + 1, hz), tag=False))

        with capturing(self._env, capture) if self._substeps else contextlib.nullcontext():
            _, reward, terminated, truncated, _ = self._env.step(gym_action)
        if self._scenario.road.engine is Engine.FAST:
            accelerate(self._env)  # vehicles spawned during the step
        self._step += 1
        world = self.world()
        events = self._events(terminated)
        events += self._tracker.events(world) if self._tracker is not None else ()
        done = terminated or truncated or any(e.kind in _ENDS for e in events)
        if done:
            self._started = False
        executed = self._executed(action, gym_action)
        return StepResult(world, float(reward), events, done, executed, substeps=tuple(frames))

    def record_substeps(self, on: bool) -> None:
        self._substeps = bool(on)

    def world(self) -> World:
        return self._world(float(self._env.time), tag=True)

    def _world(self, time_s: float, *, tag: bool) -> World:
        """The world now; ``tag`` numbers vehicles seen for the first time (a decision's world does)."""
        env = self._env
        ego = env.vehicle
        vehicles = [ego] + [v for v in env.road.vehicles if v is not ego]
        for v in vehicles if tag else ():
            self._tag(v)
        return World(
            time_s=time_s,
            step=self._step,
            vehicles=self._vehicle_states(vehicles),
            lanes=self._lanes,
            routes=tuple(self._route(v) for v in vehicles),
        )

    def clone(self) -> HighwayBackend:
        twin = copy.copy(self)
        twin._env = copy.deepcopy(self._env)  # highway-env's __deepcopy__ skips the viewer
        twin._tracker = copy.copy(self._tracker)  # its progress along the route is the twin's own
        twin._substeps = False  # a planner's lookahead needs no pictures
        return twin

    def render(self) -> np.ndarray:
        ensure_runtime_dir()
        frame = self._env.render()
        if frame is None:
            raise BackendError("highway-env returned no frame")
        return np.asarray(frame, dtype=np.uint8)

    def close(self) -> None:
        self._env.close()

    # ------------------------------------------------------------------ helpers

    def _tag(self, vehicle: object) -> None:
        if not hasattr(vehicle, _ID_ATTR):
            next_id = getattr(self._env, _NEXT_ID_ATTR)
            setattr(vehicle, _ID_ATTR, next_id)
            setattr(self._env, _NEXT_ID_ATTR, next_id + 1)

    def _make_ego_native(self) -> None:
        """Swap the ego for an IDM/MOBIL vehicle in the same state (highway-env's traffic model)."""
        env = self._env
        ego = env.vehicle
        native = IDMVehicle(
            env.road,
            ego.position,
            heading=ego.heading,
            speed=ego.speed,
            target_lane_index=getattr(ego, "target_lane_index", ego.lane_index),
            target_speed=getattr(ego, "target_speed", ego.speed),
            route=getattr(ego, "route", None),
        )
        env.road.vehicles[env.road.vehicles.index(ego)] = native
        env.controlled_vehicles = [native]
        env.action_type.controlled_vehicle = native

    def _route(self, vehicle: object) -> tuple[int, ...]:
        """The lanes ``vehicle`` will drive: the lane it steers to (its own unless it changes lane),
        then the lanes after it as highway-env's ``follow_road`` will choose them (its route where
        it has one, else the closest lane of the next road), up to :data:`ROUTE_LANES` more."""
        ids = self._lane_ids
        current = tuple(
            vehicle.target_lane_index if isinstance(vehicle, ControlledVehicle) else vehicle.lane_index
        )
        route = [ids.get(current, -1)]
        if route[0] < 0:
            return ()
        network = self._env.road.network
        planned = list(getattr(vehicle, "route", None) or [])
        for _ in range(ROUTE_LANES):
            if not network.graph.get(current[1]):
                break
            lane = network.get_lane(current)
            following = tuple(
                network.next_lane(current, route=planned, position=lane.position(lane.length, 0.0))
            )
            lane_id = ids.get(following, -1)
            if following == current or lane_id < 0:
                break
            route.append(lane_id)
            current = following
        return tuple(route)

    def _build_lanes(self) -> None:
        self._lanes, self._lane_ids = self._known_lanes.of(self._env.road.network.graph)

    def _vehicle_states(self, vehicles: list) -> VehicleStates:
        """Column by column from one pass over the vehicles, each projected on its lane once."""
        n = len(vehicles)
        ids = self._lane_ids
        lane_id, along, across, lane_heading, on_road = [], [], [], [], []
        target_lane, target_speed, idm = [], [], []
        for v in vehicles:
            lane = v.lane
            s, r = lane.local_coordinates(v.position)
            lane_id.append(ids.get(tuple(v.lane_index), -1))
            along.append(s)
            across.append(r)
            lane_heading.append(lane.heading_at(s))
            # RoadObject.on_road is lane.on_lane(position), which projects again: same s and r
            on_road.append(lane.on_lane(v.position, s, r) if type(v).on_road is _ON_ROAD else v.on_road)
            controlled = isinstance(v, ControlledVehicle)
            target_lane.append(ids.get(tuple(v.target_lane_index), -1) if controlled else -1)
            target_speed.append(v.target_speed if controlled else math.nan)
            idm.append(_idm_row(v) if isinstance(v, IDMVehicle) else _NO_IDM)
        columns = zip(*idm, strict=True)
        return VehicleStates(
            id=np.array([getattr(v, _ID_ATTR, -1) for v in vehicles], np.int64),
            position_m=np.array([v.position for v in vehicles], np.float64).reshape(n, 2),
            heading_rad=np.array([v.heading for v in vehicles], np.float64),
            speed_mps=np.array([v.speed for v in vehicles], np.float64),
            length_m=np.array([v.LENGTH for v in vehicles], np.float64),
            width_m=np.array([v.WIDTH for v in vehicles], np.float64),
            lane_id=np.array(lane_id, np.int32),
            lane_longitudinal_m=np.array(along, np.float64),
            lateral_offset_m=np.array(across, np.float64),
            lane_heading_rad=np.array(lane_heading, np.float64),
            target_lane_id=np.array(target_lane, np.int32),
            target_speed_mps=np.array(target_speed, np.float64),
            crashed=np.array([v.crashed for v in vehicles], bool),
            on_road=np.array(on_road, bool),
            idm=IDMParameters(
                **{name: np.array(c, np.float64) for name, c in zip(_IDM_FIELDS, columns, strict=True)}
            ),
        )

    def _events(self, terminated: bool) -> tuple[Event, ...]:
        env = self._env
        ego = env.vehicle
        t = float(env.time)
        events = []
        if ego.crashed:
            events.append(Event(EventKind.COLLISION, t))
        if not ego.on_road:
            events.append(Event(EventKind.OFFROAD, t))
        if terminated and not ego.crashed:
            events.append(Event(EventKind.TASK_END, t))
        if t >= self._scenario.road.duration_s - 1e-9 and not terminated:
            events.append(Event(EventKind.TIME_LIMIT, t))
        return tuple(events)

    def _executed(self, action: Action | None, gym_action: np.ndarray | int | None) -> Action:
        if isinstance(action, MetaAction):
            return action
        if action is None:  # native driver: what its model applied in the last simulation frame
            applied = self._env.vehicle.action
            return ContinuousAction(float(applied["acceleration"]), float(applied["steering"]))
        a = self._scenario.action
        if not a.longitudinal:  # steering only: the simulator holds the speed
            return ContinuousAction(0.0, _from_unit(float(gym_action[0]), *a.steering_range_rad))
        return ContinuousAction(
            _from_unit(float(gym_action[0]), *a.acceleration_range_mps2),
            _from_unit(float(gym_action[1]), *a.steering_range_rad),
        )


_ENDS = (EventKind.TIME_LIMIT, EventKind.TASK_END)  # events that end an episode the env would go on with
ROUTE_LANES = 6
"""Lanes beyond a vehicle's own that :meth:`HighwayBackend._route` follows (a roundabout exit is 3-4 lanes on)."""
_IDM_FIELDS = tuple(IDMParameters.__dataclass_fields__)
_NO_IDM = (math.nan,) * len(_IDM_FIELDS)
_ON_ROAD = RoadObject.on_road


def _idm_row(v: IDMVehicle) -> tuple[float, ...]:
    """An IDM/MOBIL vehicle's parameters, in :class:`IDMParameters`' field order."""
    return (
        v.target_speed,
        v.COMFORT_ACC_MAX,
        v.TIME_WANTED,
        v.DISTANCE_WANTED,
        v.ACC_MAX,
        -v.COMFORT_ACC_MIN,
        v.DELTA,
        v.POLITENESS,
        v.LANE_CHANGE_MIN_ACC_GAIN,
        v.LANE_CHANGE_MAX_BRAKING_IMPOSED,
    )
