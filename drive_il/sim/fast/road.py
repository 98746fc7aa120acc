"""The fast engine's road and road network: cached neighbour queries, contact and lane broad phases."""

from __future__ import annotations

import math

import numpy as np
from highway_env.road.lane import CircularLane, SineLane, StraightLane
from highway_env.road.road import Road, RoadNetwork
from highway_env.vehicle.objects import Landmark

_BROAD_PHASE_MARGIN_M = 1e-6
"""Slack added to stock's own pre-check radius before the broad phase skips a pair [m].

Rounding in the two distance computations differs by ~1e-14 m; 1e-6 m keeps the skip
strictly conservative: a skipped pair is one stock would also have rejected."""


class FastRoadNetwork(RoadNetwork):
    """``RoadNetwork`` whose closest-lane query prunes lanes by a cheap lower bound."""

    _lane_rows: tuple[list, dict] | None = None
    """([(index, lane, box)] in graph order, {index: box}); built on first use. highway-env builds a
    new network at every reset and never adds lanes to one during an episode."""

    def get_closest_lane_index(self, position: np.ndarray, heading: float | None = None, hint=None):
        # Stock: indexes[argmin(distances)] over every lane in graph order, first minimum wins. A lane
        # whose box is farther than the best exact distance so far cannot be that minimum, so it
        # is skipped; ``hint`` (the lane the vehicle was on) is evaluated first to make best small.
        rows, boxes = self.lane_rows()
        px, py = float(position[0]), float(position[1])
        hint_d = self.get_lane(hint).distance_with_heading(position, heading) if hint in boxes else None
        bound = math.inf if hint_d is None else hint_d
        best_index, best_d = None, math.inf
        for index, lane, box in rows:
            if index == hint:
                d = hint_d
            elif box is not None and box_distance(box, px, py) > bound + _BROAD_PHASE_MARGIN_M:
                continue
            else:
                d = lane.distance_with_heading(position, heading)
            if d != d:  # NaN: argmin's rules, not ours
                return super().get_closest_lane_index(position, heading)
            if best_index is None or d < best_d:
                best_index, best_d = index, d
                bound = min(bound, d)
        return best_index

    def lane_rows(self) -> tuple[list, dict]:
        """Every lane with its box (:func:`lane_box`), in graph order, and the boxes by lane index."""
        if self._lane_rows is None:
            rows = [
                ((_from, _to, _id), lane, lane_box(lane))
                for _from, to_dict in self.graph.items()
                for _to, lanes in to_dict.items()
                for _id, lane in enumerate(lanes)
            ]
            self._lane_rows = (rows, {index: box for index, _, box in rows})
        return self._lane_rows


def lane_box(lane) -> tuple[float, float, float, float, float] | None:
    """``(xmin, ymin, xmax, ymax, pad)`` such that highway-env's ``lane.distance(p)`` is at least the
    distance from p to the box minus ``pad`` [m]; None for lane shapes this engine does not bound.

    Why it is a lower bound: ``distance`` is |lateral| plus the longitudinal excess beyond the lane's
    ends, the length of a path from p to the centre line (across, then along it), so it is at least
    the Euclidean distance to the centre line, which is at least the distance to the centre line's
    box. A sine lane's centre line wanders ``amplitude`` from its straight base line: that is the pad.
    ``distance_with_heading`` only adds a non-negative heading term.
    """
    if isinstance(lane, StraightLane) and math.isfinite(lane.length):
        pad = abs(float(lane.amplitude)) if isinstance(lane, SineLane) else 0.0
        if type(lane) not in (StraightLane, SineLane):
            return None
        xs, ys = (float(lane.start[0]), float(lane.end[0])), (float(lane.start[1]), float(lane.end[1]))
        return (min(xs), min(ys), max(xs), max(ys), pad)
    if type(lane) is CircularLane:
        lo, hi = sorted((float(lane.start_phase), float(lane.end_phase)))
        angles = [lo, hi] + [
            k * math.pi / 2 for k in range(math.ceil(lo / (math.pi / 2)), math.floor(hi / (math.pi / 2)) + 1)
        ]
        cx, cy, r = float(lane.center[0]), float(lane.center[1]), float(lane.radius)
        xs = [cx + r * math.cos(a) for a in angles]
        ys = [cy + r * math.sin(a) for a in angles]
        return (min(xs), min(ys), max(xs), max(ys), 0.0)
    return None


def box_distance(box, px: float, py: float) -> float:
    """A lower bound of the Euclidean distance from (px, py) to what ``box`` bounds [m] (max-norm)."""
    xmin, ymin, xmax, ymax, pad = box
    return max(xmin - px, px - xmax, ymin - py, py - ymax) - pad


_OBJECTS, _ON_LANE = "objects", "on_lane"
"""Keys of :attr:`FastRoad._matched` beside the query lane indexes (tuples)."""


class FastRoad(Road):
    """``Road`` with cached neighbour queries during the decision phase and a contact broad phase."""

    _coords: dict | None = None
    """During :meth:`act`: ``{(id(lane), id(object)): (s, lateral)}``; None otherwise."""
    _matched: dict | None = None
    """During :meth:`act`: per query lane index, the ``(s_v, object)`` pairs stock's scan would see."""

    _directions: dict | None = None
    """During :meth:`act`: ``{id(object): its unit heading vector}`` (see :meth:`direction_of`)."""

    def act(self) -> None:
        self._coords, self._matched, self._directions = {}, {}, {}
        try:
            super().act()
        finally:
            self._coords = self._matched = self._directions = None

    def direction_of(self, obj) -> np.ndarray:
        """``obj.direction`` (highway-env's ``[cos h, sin h]``), once per decision phase: headings
        change only when vehicles step."""
        if self._directions is None:
            return obj.direction
        hit = self._directions.get(id(obj))
        if hit is None:
            hit = self._directions[id(obj)] = obj.direction
        return hit

    def neighbour_vehicles(self, vehicle, lane_index=None):
        if self._matched is None:  # outside the decision phase positions may move: stock path
            return super().neighbour_vehicles(vehicle, lane_index)
        lane_index = lane_index or vehicle.lane_index
        if not lane_index:
            return None, None
        lane = self.network.get_lane(lane_index)
        s = self._local(lane, vehicle)[0]
        s_front = s_rear = None
        v_front = v_rear = None
        for s_v, v in self._candidates(lane_index, lane):
            if v is vehicle:
                continue
            if s <= s_v and (s_front is None or s_v <= s_front):
                s_front = s_v
                v_front = v
            if s_v < s and (s_rear is None or s_v > s_rear):
                s_rear = s_v
                v_rear = v
        return v_front, v_rear

    def _local(self, lane, obj) -> tuple[float, float]:
        """``lane.local_coordinates(obj.position)``, cached for the decision phase."""
        key = (id(lane), id(obj))
        hit = self._coords.get(key)
        if hit is None:
            hit = self._coords[key] = lane.local_coordinates(obj.position)
        return hit

    def _candidates(self, lane_index, lane) -> list:
        """Every object stock's scan matches on ``lane_index``, with its offset coordinate, in order.

        Stock takes, for each object in order, the first lane of (this lane, then its connected
        lanes) the object is on; :meth:`_on_lane` answers "is it on that lane" once per lane.
        """
        matched = self._matched.get(lane_index)
        if matched is not None:
            return matched
        lanes_offsets = [(lane, 0, lane_index)]
        if self.neighbour_vehicles_connected_lanes:
            lanes_offsets += _connected(self.network, lane_index, lane)
        searches = [
            (self._on_lane(index, search_lane), offset) for search_lane, offset, index in lanes_offsets
        ]
        matched = []
        for k, v in enumerate(self._objects):
            for on_lane, offset in searches:
                s_v = on_lane.get(k)
                if s_v is not None:
                    matched.append((s_v + offset, v))
                    break
        self._matched[lane_index] = matched
        return matched

    @property
    def _objects(self) -> list:
        """What stock's neighbour scan iterates: vehicles, then objects, landmarks left out (as stock skips them)."""
        listed = self._matched.get(_OBJECTS)
        if listed is None:
            listed = self._matched[_OBJECTS] = [
                v for v in self.vehicles + self.objects if not isinstance(v, Landmark)
            ]
        return listed

    def _on_lane(self, index, lane) -> dict[int, float]:
        """``{position in _objects: s}`` of the objects on ``lane`` by stock's test (margin 1 m).

        An object farther from the lane's box than that test allows (half the width plus the 1 m
        margin laterally, a vehicle length beyond either end) is not localised on it at all.
        """
        key = (_ON_LANE, index)
        hit = self._matched.get(key)
        if hit is not None:
            return hit
        box = self.network.lane_rows()[1].get(index) if isinstance(self.network, FastRoadNetwork) else None
        reach = 0.0
        if box is not None:  # boxed lanes (straight, sine, circular) have a constant width
            reach = lane.width / 2 + 1 + lane.VEHICLE_LENGTH + _BROAD_PHASE_MARGIN_M
        hit = {}
        for k, v in enumerate(self._objects):
            if box is not None and box_distance(box, float(v.position[0]), float(v.position[1])) > reach:
                continue
            s_v, lat_v = self._local(lane, v)
            if lane.on_lane(v.position, s_v, lat_v, margin=1):
                hit[k] = s_v
        self._matched[key] = hit
        return hit

    def lane_coordinates(self, lane, obj) -> tuple:
        """``lane.local_coordinates(obj.position)``: from the decision phase's cache while it lasts."""
        if self._coords is None:
            return lane.local_coordinates(obj.position)
        return self._local(lane, obj)

    def step(self, dt: float) -> None:
        for vehicle in self.vehicles:
            vehicle.step(dt)
        vehicles, objects = self.vehicles, self.objects
        for i, j in _contact_candidates(vehicles, objects, dt):
            vehicles[i].handle_collisions(
                vehicles[j] if j < len(vehicles) else objects[j - len(vehicles)], dt
            )


def _connected(network: RoadNetwork, lane_index, lane) -> list:
    """The connected (lane, offset, index) of stock ``neighbour_vehicles`` (connected-lanes mode), in order."""
    out = []
    _from, _to, _id = lane_index
    for next_to, next_lanes in network.graph.get(_to, {}).items():
        if _id < len(next_lanes):
            out.append((next_lanes[_id], lane.length, (_to, next_to, _id)))
        elif next_lanes:
            out.append((next_lanes[0], lane.length, (_to, next_to, 0)))
    for prev_from, to_dict in network.graph.items():
        if _from in to_dict:
            prev_lanes = to_dict[_from]
            if _id < len(prev_lanes):
                prev_lane, prev_id = prev_lanes[_id], _id
            elif prev_lanes:
                prev_lane, prev_id = prev_lanes[0], 0
            else:
                continue
            out.append((prev_lane, -prev_lane.length, (prev_from, _from, prev_id)))
    return out


def _contact_candidates(vehicles: list, objects: list, dt: float) -> list[tuple[int, int]]:
    """The (i, j) pairs stock ``Road.step`` tests, in its order, minus those its pre-check rejects.

    Stock tests vehicle i against vehicles j > i, then against every object (index
    ``len(vehicles) + k`` here). Its ``_is_colliding`` returns "no contact" at once when
    ``|p_j - p_i| > (diag_i + diag_j) / 2 + speed_i dt``; a pair further apart than that plus
    :data:`_BROAD_PHASE_MARGIN_M` is skipped. Pairs stock would dismiss earlier (not
    collidable) are kept: ``handle_collisions`` still dismisses them itself.
    """
    everything = vehicles + objects
    n, m = len(vehicles), len(everything)
    if n == 0 or m < 2:
        return []
    position = np.array([o.position for o in everything], np.float64).reshape(m, 2)
    diagonal = np.array([o.diagonal for o in everything], np.float64)
    speed = np.array([o.speed for o in vehicles], np.float64)
    gap = np.hypot(position[None, :, 0] - position[:n, None, 0], position[None, :, 1] - position[:n, None, 1])
    reach = (diagonal[:n, None] + diagonal[None, :]) / 2 + speed[:, None] * dt + _BROAD_PHASE_MARGIN_M
    later = np.arange(m)[None, :] > np.arange(n)[:, None]  # only j > i, as stock; objects (j >= n) follow
    i, j = np.nonzero((gap <= reach) & later)
    return list(zip(i.tolist(), j.tolist(), strict=True))
