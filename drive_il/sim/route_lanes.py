"""Which lanes lead where a route goes: the lane changes a route still needs from each lane, and by when.

A route (``World.routes[row]``, or a simulator's planned path) names the road segments a vehicle
will drive, in order. On a multi-lane road not every lane of a segment leads to the next one: a
highway exit starts from the rightmost lane only, an acceleration lane ends. This module works
out, for every lane of the route's segments, from the lanes alone (``Lane.successor_ids``,
``Lane.segment``, ``Lane.index_in_segment``):

- ``changes``: the fewest lane changes that still reach the route's last segment from the
  lane's start (0: the lane and its successors lead there; ``inf``: no lane change can);
- ``leave_m``: the latest distance from the lane's start at which a vehicle in it must begin
  its next change, allowing ``change_m`` of road for each change still to come (``inf`` for a
  lane that leads on);
- ``reach_m``: how far from its start the lane and its successors follow the route without a
  change (``inf`` when they reach the last segment).

Pure logic over :class:`~drive_il.sim.world.Lane` tuples: no simulator is imported, so the expert
and the backends share it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from drive_il.sim.backend import Event, EventKind
from drive_il.sim.world import EGO_INDEX, Lane, World


@dataclass(frozen=True)
class LaneNeed:
    """What the route still asks of a vehicle at the start of one lane (see the module docstring).

    Attributes:
        changes: lane changes still needed (``inf``: the route cannot be reached from this lane).
        leave_m: latest distance from the lane's start to begin the next change [m] (``inf``: stay).
        reach_m: distance from the lane's start along which it follows the route unchanged [m].
    """

    changes: float
    leave_m: float
    reach_m: float

    @property
    def leads_on(self) -> bool:
        """Whether the lane leads to the route's last segment with no lane change."""
        return self.changes == 0


ARRIVED = LaneNeed(changes=0.0, leave_m=math.inf, reach_m=math.inf)
"""Every lane of the route's last segment."""
UNREACHABLE = LaneNeed(changes=math.inf, leave_m=math.inf, reach_m=0.0)


def route_segments(route: Sequence[int], lanes: Sequence[Lane]) -> tuple[str, ...]:
    """The road segments of a route of lane ids, in order, each once (a lane change repeats none)."""
    out: list[str] = []
    for lane_id in route:
        segment = lanes[lane_id].segment
        if not out or out[-1] != segment:
            out.append(segment)
    return tuple(out)


def lane_needs(lanes: Sequence[Lane], segments: Sequence[str], *, change_m: float) -> dict[int, LaneNeed]:
    """:class:`LaneNeed` of every lane on the route's ``segments``, by lane id.

    Backwards from the last segment: a lane with a successor on the next segment inherits that
    successor's need, pushed back by its own length; a lane without one must move sideways to
    the nearest lane of its segment that has (each change costs one, and ``change_m`` of road
    before that lane's end or its own deadline). Fewest changes win, then the latest deadline,
    so a lane that goes straight on is preferred to an equal detour through its neighbours.
    """
    if not segments:
        return {}
    by_segment: dict[str, list[Lane]] = {s: [] for s in segments}
    for lane in lanes:
        if lane.segment in by_segment:
            by_segment[lane.segment].append(lane)
    needs = {lane.id: ARRIVED for lane in by_segment[segments[-1]]}
    for i in range(len(segments) - 2, -1, -1):
        if segments[i] == segments[-1]:
            continue
        group = sorted(by_segment[segments[i]], key=lambda lane: lane.index_in_segment)
        straight = {lane.id: _straight(lane, lanes, segments[i + 1], needs) for lane in group}
        for lane in group:
            needs[lane.id] = _best(lane, group, straight, change_m)
    return needs


def _straight(lane: Lane, lanes: Sequence[Lane], following: str, needs: dict[int, LaneNeed]) -> LaneNeed:
    """The need of driving straight on from ``lane`` into the next segment (UNREACHABLE without a successor there)."""
    onward = [needs[s] for s in lane.successor_ids if lanes[s].segment == following and s in needs]
    if not onward:
        return UNREACHABLE
    best = min(onward, key=_rank)
    return LaneNeed(best.changes, lane.length_m + best.leave_m, lane.length_m + best.reach_m)


def _best(lane: Lane, group: list[Lane], straight: dict[int, LaneNeed], change_m: float) -> LaneNeed:
    """The cheapest way on from ``lane``: straight, or sideways to a lane of its segment that goes straight."""
    own = straight[lane.id]
    reach = own.reach_m if math.isfinite(own.changes) else lane.length_m
    options = [own]
    for other in group:
        via = straight[other.id]
        if other.id == lane.id or not math.isfinite(via.changes):
            continue
        sideways = abs(other.index_in_segment - lane.index_in_segment)
        leave = min(lane.length_m, via.leave_m) - sideways * change_m
        options.append(LaneNeed(via.changes + sideways, leave, reach))
    best = min(options, key=_rank)
    return LaneNeed(best.changes, best.leave_m, reach)


def _rank(need: LaneNeed) -> tuple[float, float]:
    return (need.changes, -need.leave_m)


class RouteTracker:
    """Follows the ego along the route planned at reset and says when it reaches or misses its destination.

    :attr:`~drive_il.sim.backend.EventKind.DESTINATION` once the ego's lane (or the lane it steers
    to) leads to the route's last segment with no lane change. A lane of the last segment itself
    counts only when the ego was, at the decision before, on (or steering to) a lane before it at
    most one lane change from one that led there (it may have changed into the exit lane and left
    its end between two decisions): highway-env's route following swerves a vehicle that reaches
    the end of the wrong lane across all the lanes beside it onto the next road of its route, and
    that is no exit taken.
    :attr:`~drive_il.sim.backend.EventKind.OFF_ROUTE` once, before that, the ego is on a lane from
    which no lane change reaches the destination; nothing follows it. After DESTINATION,
    :attr:`~drive_il.sim.backend.EventKind.TASK_END` (detail ``arrived``) when the ego, on a lane of
    the last segment, would pass that lane's end before the next decision (``decision_dt_s`` at its
    speed): it has arrived, and the episode is over (an exit ramp's lane ends where the
    simulator's road does).
    """

    def __init__(self, lanes: Sequence[Lane], segments: Sequence[str], *, decision_dt_s: float) -> None:
        self._lanes = lanes
        self._last = segments[-1]
        self._needs = lane_needs(lanes, segments, change_m=0.0)
        self._dt = decision_dt_s
        self._close = False
        """Whether, at the last decision, the ego was within one lane change of the destination's lanes."""
        self._state = EventKind.TIME_LIMIT
        """What the tracker has said last: TIME_LIMIT (nothing yet), DESTINATION, OFF_ROUTE or TASK_END."""

    @classmethod
    def begin(
        cls, lanes: Sequence[Lane], segments: Sequence[str], world: World, *, decision_dt_s: float
    ) -> RouteTracker | None:
        """A tracker started on the episode's first ``world``; None without a route (no ``segments``)."""
        if not segments:
            return None
        tracker = cls(lanes, segments, decision_dt_s=decision_dt_s)
        tracker.start(world)
        return tracker

    def start(self, world: World) -> None:
        """Take the first world of an episode."""
        self._close = any(self._close_to(lane) for lane in _ego_lanes(world))
        self._state = EventKind.TIME_LIMIT

    def events(self, world: World) -> tuple[Event, ...]:
        """The route events of the step that ended in ``world``."""
        event = None
        if self._state is EventKind.TIME_LIMIT:
            event = self._en_route(world)
        if self._state is EventKind.DESTINATION and self._arrives(world):
            event, self._state = Event(EventKind.TASK_END, world.time_s, "arrived"), EventKind.TASK_END
        return () if event is None else (event,)

    def _en_route(self, world: World) -> Event | None:
        lanes = _ego_lanes(world)
        reached = [lane for lane in lanes if self._leads(lane) and (self._before_last(lane) or self._close)]
        self._close = any(self._close_to(lane) for lane in lanes)
        if reached:
            self._state = EventKind.DESTINATION
            return Event(EventKind.DESTINATION, world.time_s, self._lanes[reached[0]].key)
        own = lanes[0]
        if own < 0 or not math.isfinite(self._needs.get(own, UNREACHABLE).changes):
            self._state = EventKind.OFF_ROUTE
            return Event(EventKind.OFF_ROUTE, world.time_s, self._lanes[own].key if own >= 0 else "")
        return None

    def _arrives(self, world: World) -> bool:
        v = world.vehicles
        own = int(v.lane_id[EGO_INDEX])
        if own < 0 or self._before_last(own):
            return False
        remaining = self._lanes[own].length_m - float(v.lane_longitudinal_m[EGO_INDEX])
        return remaining <= max(float(v.speed_mps[EGO_INDEX]), 0.0) * self._dt

    def _leads(self, lane_id: int) -> bool:
        need = self._needs.get(lane_id)
        return need is not None and need.leads_on

    def _before_last(self, lane_id: int) -> bool:
        return self._lanes[lane_id].segment != self._last

    def _close_to(self, lane_id: int) -> bool:
        """A lane before the last segment from which one lane change at most leads to the destination."""
        need = self._needs.get(lane_id)
        return need is not None and need.changes <= 1 and self._before_last(lane_id)


def _ego_lanes(world: World) -> tuple[int, int]:
    """The ego's lane id and the id of the lane it steers to (-1 when unknown)."""
    v = world.vehicles
    return int(v.lane_id[EGO_INDEX]), int(v.target_lane_id[EGO_INDEX])
