"""The SUMO backend through libsumo: SUMO's traffic behind the :class:`Backend` interface.

libsumo runs SUMO inside this process, several times faster than TraCI, but it
holds **one simulation per process**. Parallel work therefore uses processes
(the runner's pool), and :meth:`SumoBackend.clone` cannot copy the simulator:
a clone shares the process's simulation, and whichever backend object is used
next first rebuilds its own state by re-simulating its episode from the seed and
its action history (the backend is deterministic, so this is exact). SUMO's own
``saveState``/``loadState`` was tried and is not exact here: vehicles a flow
inserts after a reload differ (random departures, speed factors). Switching
therefore costs a re-simulation of the episode so far, so planners that clone a
lot (``lookahead``, AggreVaTe) are much slower on SUMO than on highway-env.

The world is read with subscriptions (each vehicle's state is subscribed when it
departs; a context subscription around the ego serves the per-step collision and
emergency-braking checks), and converted to World arrays only at decision steps.
See :mod:`drive_il.sim.sumo_net` for the mirrored World frame and
:mod:`drive_il.sim.sumo_ego` for how a policy's ego moves.
"""

from __future__ import annotations

import copy
import math
import weakref

import libsumo
import numpy as np
from libsumo import constants as tc

from drive_il.config import Scenario
from drive_il.errors import BackendError
from drive_il.sim.actions import Action, ActionSpace, ContinuousAction, MetaAction
from drive_il.sim.backend import Backend, EgoDriver, Event, EventKind, StepResult, check_action
from drive_il.sim.sumo_ego import EgoState, MetaTargets, boxes_overlap, nearest_speed_index, track
from drive_il.sim.sumo_net import RoadNetwork, mirror, network_file, read_network, sumo_reason, sumo_stderr
from drive_il.sim.sumo_routes import RouteTable, carried_lane_index
from drive_il.sim.sumo_world import VehicleCache, idm_deltas, render_world, vehicle_routes, vehicle_states
from drive_il.sim.world import World

EGO_ID = "ego"
EGO_ROUTE_ID = "ego_route"
VEHICLE_VARS = (tc.VAR_POSITION, tc.VAR_ANGLE, tc.VAR_SPEED, tc.VAR_LANE_ID, tc.VAR_LANEPOSITION,
                tc.VAR_LANEPOSITION_LAT, tc.VAR_ACCELERATION, tc.VAR_ROUTE_INDEX)  # fmt: skip
SIMULATION_VARS = (tc.VAR_DEPARTED_VEHICLES_IDS, tc.VAR_ARRIVED_VEHICLES_IDS)
CONTEXT_VARS = (tc.VAR_POSITION, tc.VAR_ANGLE, tc.VAR_ACCELERATION)
CONTEXT_RANGE_M = 60.0
"""Vehicles this close to the ego are checked every SUMO step for contact and emergency braking."""
DEFAULT_TARGET_SPEEDS_MPS = (20.0, 25.0, 30.0)
ENTRY_TIMEOUT_S = 120.0
"""How long SUMO may keep the ego waiting for a gap to enter before the reset fails."""
MOVE_TO_XY_KEEP_ROUTE = 1
"""moveToXY maps the ego onto its route's edges only (never onto a ramp it does not take)."""

_TRACI_ERRORS = (libsumo.TraCIException, libsumo.libsumo.TraCIException)


class _Simulation:
    """The process's one libsumo simulation: which backend object's state it holds, and switching."""

    args: list[str] | None = None
    owner: weakref.ref | None = None

    @classmethod
    def load(cls, args: list[str]) -> None:
        if cls.args is None:
            libsumo.start(["sumo", *args])
        else:
            libsumo.load(args)
        cls.args = list(args)

    @classmethod
    def close(cls) -> None:
        if cls.args is not None:
            libsumo.close()
        cls.args, cls.owner = None, None


class SumoBackend(Backend):
    """SUMO on a scenario's network and demand, the ego driven by a policy or by SUMO's own models."""

    def __init__(self, scenario: Scenario) -> None:
        if scenario.sumo is None:
            raise BackendError("the SUMO backend needs a scenario with a sumo: section")
        self._scenario = scenario
        self._config = scenario.sumo
        self._net_path = network_file(self._config)
        self._network: RoadNetwork = read_network(self._net_path)
        self._routes = RouteTable(self._network)
        a = scenario.action
        self._speeds = tuple(a.target_speeds_mps or DEFAULT_TARGET_SPEEDS_MPS)
        self._dt_s = self._config.step_length_s
        self._driver = EgoDriver.EXTERNAL
        self._started = False
        self._seed: int | None = None
        self._history: list[Action | None] = []
        self._deltas = idm_deltas(self._config.routes)
        self._cache = VehicleCache(deltas=self._deltas)
        self._last_world: World | None = None
        self._ego: EgoState | None = None
        self._targets: MetaTargets | None = None
        self._step = 0
        self._t0_s = 0.0
        self._crashed = False
        self._on_road = True
        self._ego_lane = -1
        self._substeps = False

    # ------------------------------------------------------------------ interface

    @property
    def action_space(self) -> ActionSpace:
        return self._scenario.action.space

    @property
    def decision_dt_s(self) -> float:
        return 1.0 / self._config.decision_hz

    @property
    def version(self) -> str:
        return f"{libsumo.getVersion()[1]} (libsumo)"

    def _args(self, seed: int) -> list[str]:
        c = self._config
        sumo_seed = int(np.random.SeedSequence([int(seed), c.seed]).generate_state(1)[0] % 2**31)
        return [
            "--net-file", str(self._net_path), "--additional-files", ",".join(c.routes),
            "--step-length", repr(c.step_length_s), "--seed", str(sumo_seed), "--scale", repr(c.demand_scale),
            "--collision.action", c.collision_action.value, "--collision.mingap-factor", "0",
            "--collision.check-junctions", "true", "--time-to-teleport", repr(c.time_to_teleport_s),
            "--no-step-log", "true", "--no-warnings", "true",
            "--duration-log.disable", "true", "--begin", "0",
        ]  # fmt: skip

    def reset(self, seed: int, *, ego_driver: EgoDriver = EgoDriver.EXTERNAL) -> World:
        self._seed, self._history = int(seed), []
        return self._start(int(seed), ego_driver)

    def _start(self, seed: int, ego_driver: EgoDriver) -> World:
        printed: list[str] = []
        try:
            with sumo_stderr() as printed:
                _Simulation.load(self._args(seed))
            _Simulation.owner = weakref.ref(self)
            self._cache = VehicleCache(deltas=self._deltas)
            self._enter_ego()
        except _TRACI_ERRORS as exc:
            raise BackendError(f"libsumo: {sumo_reason(exc, printed)}") from None
        self._driver = ego_driver
        self._step, self._crashed, self._on_road = 0, False, True
        self._t0_s = libsumo.simulation.getTime()
        self._take_ego_controls()
        self._ego = self._ego_from_sumo()
        self._ego_lane = self._locate_ego()
        lane = self._network.lanes[self._ego_lane]
        self._targets = MetaTargets(
            lane.index_in_segment, nearest_speed_index(self._ego.speed_mps, self._speeds), self._speeds
        )
        self._started = True
        return self.world()

    def _enter_ego(self) -> None:
        c = self._config
        libsumo.route.add(EGO_ROUTE_ID, list(c.ego.route))
        libsumo.vehicle.add(
            EGO_ID, EGO_ROUTE_ID, typeID=c.ego.vtype, depart=repr(c.ego.depart_time_s),
            departLane=c.ego.depart_lane, departPos=c.ego.depart_pos, departSpeed=c.ego.depart_speed,
        )  # fmt: skip
        libsumo.simulation.subscribe(SIMULATION_VARS)
        libsumo.simulationStep(c.ego.depart_time_s)
        deadline = c.ego.depart_time_s + ENTRY_TIMEOUT_S
        while EGO_ID not in libsumo.vehicle.getIDList():
            if libsumo.simulation.getTime() > deadline:
                raise BackendError(f"the ego found no gap to enter within {ENTRY_TIMEOUT_S:.0f} s")
            libsumo.simulationStep()
        self._subscribe_all()

    def _take_ego_controls(self) -> None:
        if self._driver is EgoDriver.EXTERNAL:
            libsumo.vehicle.setSpeedMode(EGO_ID, 0)  # no safe speed, no accel/decel bounds: mistakes are real
            libsumo.vehicle.setLaneChangeMode(EGO_ID, 0)  # SUMO never changes the ego's lane on its own

    def _subscribe_all(self) -> None:
        for vid in libsumo.vehicle.getIDList():
            self._subscribe(vid)
        libsumo.simulation.subscribe(SIMULATION_VARS)
        libsumo.vehicle.subscribeContext(EGO_ID, tc.CMD_GET_VEHICLE_VARIABLE, CONTEXT_RANGE_M, CONTEXT_VARS)

    def _subscribe(self, vid: str) -> None:
        libsumo.vehicle.subscribe(vid, VEHICLE_VARS)
        self._cache.add(vid)

    def step(self, action: Action | None) -> StepResult:
        if not self._started:
            raise RuntimeError("step() before reset()")
        check_action(self.action_space, action, self._driver)
        self._activate()
        self._history.append(action)
        return self._advance(action)

    def _advance(self, action: Action | None) -> StepResult:
        if isinstance(action, MetaAction):
            segment = self._network.lanes[self._ego_lane].segment
            internal = self._network.is_internal(self._ego_lane)  # inside a junction: no lane to change to
            self._targets.apply(action, lanes=None if internal else len(self._network.edge_lanes[segment]))
        events: list[Event] = []
        frames: list[World] = []
        executed: Action | None = action
        n = self._config.steps_per_decision
        try:
            for k in range(n):
                applied = self._drive_ego(action)
                if k == 0 and applied is not None and not isinstance(action, MetaAction):
                    executed = applied
                libsumo.simulationStep()
                events += self._sumo_step_events()
                if k == 0 and action is None:
                    executed = ContinuousAction(float(libsumo.vehicle.getAcceleration(EGO_ID)), 0.0)
                if any(
                    e.kind in (EventKind.COLLISION, EventKind.TASK_END, EventKind.LEFT_NETWORK)
                    for e in events
                ):
                    break
                if self._substeps and k < n - 1 and not self._ego_gone():
                    frames.append(self._world_now())  # reads subscriptions only: the episode is unchanged
        except _TRACI_ERRORS as exc:
            self._started = False
            raise BackendError(f"libsumo: {exc}") from None
        self._step += 1
        events = events_unique(events)
        t = self._time_s()
        if t >= self._config.duration_s - 1e-9 and not events_end(events):
            events.append(Event(EventKind.TIME_LIMIT, t))
        done = events_end(events)
        world = self._last_world if self._ego_gone() else self.world()
        if done:
            self._started = False
        reward = float(world.vehicles.speed_mps[0]) / max(self._speeds[-1], 1.0) - (
            1.0 if self._crashed else 0.0
        )
        executed = executed or ContinuousAction(0.0, 0.0)
        return StepResult(world, reward, tuple(events), done, executed, substeps=tuple(frames))

    def record_substeps(self, on: bool) -> None:
        self._substeps = bool(on)

    def world(self) -> World:
        self._activate()
        self._last_world = self._world_now()
        return self._last_world

    def _world_now(self) -> World:
        """The world of the simulation as it is; unlike :meth:`world`, not kept as the ego's last."""
        results = libsumo.vehicle.getAllSubscriptionResults()
        ego_state = self._ego if self._driver is EgoDriver.EXTERNAL else None
        states = vehicle_states(
            results, cache=self._cache, network=self._network, ego_id=EGO_ID, ego=ego_state,
            ego_lane=self._ego_lane, crashed=self._crashed, on_road=self._on_road,
            ego_targets=self._targets if self.action_space is ActionSpace.DISCRETE_META else None,
        )  # fmt: skip
        routes = vehicle_routes(results, states, cache=self._cache, table=self._routes, ego_id=EGO_ID)
        return World(
            time_s=self._time_s(), step=self._step, vehicles=states, lanes=self._network.lanes, routes=routes
        )

    def clone(self) -> SumoBackend:
        """A twin sharing the process's simulation, restored by re-simulation on use (see the module docstring)."""
        twin = copy.copy(self)
        twin._history = list(self._history)
        twin._substeps = False  # a planner's lookahead needs no pictures
        twin._cache = copy.deepcopy(self._cache)
        twin._ego, twin._targets = copy.deepcopy(self._ego), copy.deepcopy(self._targets)
        return twin

    def render(self) -> np.ndarray:
        return render_world(self.world(), self._network)

    def close(self) -> None:
        if _Simulation.owner is not None and _Simulation.owner() in (self, None):
            _Simulation.close()
        self._started = False

    # ------------------------------------------------------------------ helpers

    def _activate(self) -> None:
        """Make the process's simulation hold this object's state (a no-op unless clones are in use)."""
        owner = _Simulation.owner() if _Simulation.owner is not None else None
        if owner is self:
            return
        if self._seed is None:
            raise BackendError("this SUMO backend was never reset (libsumo holds one simulation per process)")
        self._start(self._seed, self._driver)
        for action in self._history:
            self._advance(action)

    def _time_s(self) -> float:
        return round(libsumo.simulation.getTime() - self._t0_s, 9)

    def _ego_gone(self) -> bool:
        return EGO_ID not in self._cache.present

    def _ego_from_sumo(self) -> EgoState:
        x, y = libsumo.vehicle.getPosition(EGO_ID)
        heading = math.radians(libsumo.vehicle.getAngle(EGO_ID)) - math.pi / 2  # compass -> mirrored World
        half = 0.5 * libsumo.vehicle.getLength(EGO_ID)
        return EgoState(x - half * math.cos(heading), -y - half * math.sin(heading), heading,
                        libsumo.vehicle.getSpeed(EGO_ID))  # fmt: skip

    def _locate_ego(self) -> int:
        """The ego's lane: the lane of SUMO's edge whose centre line is nearest; sets on_road."""
        edge = libsumo.vehicle.getRoadID(EGO_ID)
        candidates = self._network.edge_lanes.get(edge)
        if not candidates:
            return self._ego_lane
        point = np.array([self._ego.x_m, self._ego.y_m])
        offsets = [abs(self._network.geometry[i].project(point)[1]) for i in candidates]
        best = candidates[int(np.argmin(offsets))]
        self._on_road = min(offsets) <= 0.5 * self._network.lanes[best].width_m + 1e-9
        return best

    def _drive_ego(self, action: Action | None) -> ContinuousAction | None:
        """Integrate and place the ego for one SUMO step; returns the control applied."""
        if action is None:
            return None
        length = self._cache.length_m[EGO_ID]
        a = self._scenario.action
        if isinstance(action, MetaAction):
            control = self._meta_control(length)
        else:
            control = ContinuousAction(
                float(np.clip(action.acceleration_mps2, *a.acceleration_range_mps2)),
                float(np.clip(action.steering_rad, *a.steering_range_rad)),
            )
        self._ego.advance(
            accel_mps2=control.acceleration_mps2,
            steering_rad=control.steering_rad,
            length_m=length,
            dt_s=self._dt_s,
        )
        fx, fy = self._ego.front_m(length)
        angle = (math.degrees(self._ego.heading_rad) + 90.0) % 360.0
        libsumo.vehicle.setSpeed(EGO_ID, self._ego.speed_mps)
        libsumo.vehicle.moveToXY(EGO_ID, "", -1, fx, -fy, angle, MOVE_TO_XY_KEEP_ROUTE)
        return control

    def _meta_control(self, length_m: float) -> ContinuousAction:
        edge = self._network.lanes[self._ego_lane].segment
        by_index = {self._network.lanes[i].index_in_segment: i for i in self._network.edge_lanes[edge]}
        if not self._network.is_internal(self._ego_lane):  # inside a junction the ego follows its lane
            self._targets.lane_index = min(self._targets.lane_index, len(by_index) - 1)
        geometry = self._network.geometry[by_index.get(self._targets.lane_index, self._ego_lane)]
        s, lateral, _ = geometry.project(np.array([self._ego.x_m, self._ego.y_m]))
        ahead = geometry.heading_at(s + self._ego.speed_mps * 0.1)
        return track(
            self._ego, target_speed_mps=self._targets.speed_mps, lateral_to_target_m=lateral,
            target_heading_rad=ahead, length_m=length_m, accel_range_mps2=self._scenario.action.acceleration_range_mps2,
        )  # fmt: skip

    def _sumo_step_events(self) -> list[Event]:
        t = self._time_s()
        events = []
        changes = libsumo.simulation.getSubscriptionResults()
        for vid in changes.get(tc.VAR_DEPARTED_VEHICLES_IDS, ()):
            self._subscribe(vid)
        gone = changes.get(tc.VAR_ARRIVED_VEHICLES_IDS, ())
        self._cache.present.difference_update(gone)
        # SUMO checks gaps along lanes against the ego's single-lane stand-in, which jumps to the new
        # lane's centre mid-change: for a policy's ego only the true-box contact check below counts.
        proxy = self._driver is EgoDriver.EXTERNAL
        for collision in () if proxy else libsumo.simulation.getCollisions():
            if EGO_ID in (collision.collider, collision.victim):
                other = collision.victim if collision.collider == EGO_ID else collision.collider
                events.append(Event(EventKind.COLLISION, t, f"with {other} ({collision.type})"))
        for vid in libsumo.simulation.getStartingTeleportIDList():
            events.append(Event(EventKind.TELEPORT, t, vid))
        if EGO_ID in gone:
            arrived = not events  # SUMO removed it without a collision: the end of its route
            kind = EventKind.TASK_END if arrived and not events else EventKind.LEFT_NETWORK
            return [*events, Event(kind, t, "the ego reached the end of its route" if arrived else "")]
        if self._driver is EgoDriver.EXTERNAL:
            lane, self._ego_lane = self._ego_lane, self._locate_ego()
            if self._network.lanes[lane].segment != self._network.lanes[self._ego_lane].segment:
                self._targets.lane_index = carried_lane_index(
                    self._network, lane, self._targets.lane_index, self._ego_lane
                )
            if not self._on_road:
                events.append(Event(EventKind.OFFROAD, t))
        else:
            self._ego = self._ego_from_sumo()
            self._ego_lane = self._network.lane_ids.get(libsumo.vehicle.getLaneID(EGO_ID), self._ego_lane)
        events += self._contact_events(t)
        if any(e.kind is EventKind.COLLISION for e in events):
            self._crashed = True
        return events

    def _contact_events(self, t: float) -> list[Event]:
        """Box overlap with any nearby vehicle (SUMO checks only along lanes) and hard braking near the ego."""
        near = libsumo.vehicle.getContextSubscriptionResults(EGO_ID)
        reach = self._cache.length_m[EGO_ID] + 13.0  # no vehicle is longer: farther centres cannot touch
        ex, ey = self._ego.x_m, -self._ego.y_m  # SUMO frame
        others = [
            vid for vid, values in near.items()
            if vid != EGO_ID and math.hypot(values[tc.VAR_POSITION][0] - ex, values[tc.VAR_POSITION][1] - ey) < reach
        ]  # fmt: skip
        events = []
        if others:
            pos = np.array([near[v][tc.VAR_POSITION] for v in others])
            heading = np.radians([near[v][tc.VAR_ANGLE] for v in others]) - math.pi / 2
            length = np.array([self._cache.length_m[v] for v in others])
            centre = mirror(pos) - 0.5 * length[:, None] * np.stack([np.cos(heading), np.sin(heading)], 1)
            sizes = np.stack([length, [self._cache.width_m[v] for v in others]], 1)
            ego_size = (self._cache.length_m[EGO_ID], self._cache.width_m[EGO_ID])
            hit = boxes_overlap(np.array([self._ego.x_m, self._ego.y_m]), self._ego.heading_rad, ego_size,
                                centre, heading, sizes)  # fmt: skip
            events += [Event(EventKind.COLLISION, t, f"with {v} (contact)") for v in np.asarray(others)[hit]]
        margin = self._config.emergency_decel_margin_mps2
        for vid, values in near.items():
            if values[tc.VAR_ACCELERATION] < -(self._cache.decel_mps2[vid] + margin):
                events.append(
                    Event(EventKind.EMERGENCY_BRAKE, t, f"{vid} at {values[tc.VAR_ACCELERATION]:.1f} m/s^2")
                )
        return events


def events_unique(events: list[Event]) -> list[Event]:
    """One event per kind and vehicle per decision (a vehicle brakes hard over several SUMO steps)."""
    seen, out = set(), []
    for event in events:
        key = (event.kind, event.detail.split(" ")[0])
        if key not in seen:
            seen.add(key)
            out.append(event)
    return out


def events_end(events: list[Event]) -> bool:
    from drive_il.sim.backend import TERMINAL_EVENTS

    return any(e.kind in TERMINAL_EVENTS for e in events)
