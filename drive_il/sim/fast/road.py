"""The fast engine's road: cached lane projections, neighbour queries over them, pruned contacts."""

from __future__ import annotations

import functools

import numpy as np
from highway_env.road.road import Road
from highway_env.vehicle.objects import Landmark

from drive_il.sim.fast.contacts import resolve_contacts
from drive_il.sim.fast.geometry import maybe_on, on_lane
from drive_il.sim.fast.network import FastRoadNetwork, connected_lanes


def lane_coordinates(road: Road, lane, obj) -> tuple[float, float]:
    """``lane.local_coordinates(obj.position)``: from the fast road's cache when ``road`` is one.

    The hot path of every IDM and steering computation, so the cache hit is read here directly.
    """
    if isinstance(road, FastRoad) and not road._moving:
        coords = road._coords
        if coords is not None:
            hit = coords.get((id(lane), id(obj)))
            if hit is not None:
                return hit
        return road._local(lane, obj)
    return lane.local_coordinates(obj.position)


class FastRoad(Road):
    """``Road`` with cached lane projections, neighbour queries over them and a contact broad phase.

    Why the caches are exact: a vehicle's position changes only inside ``Vehicle.step`` (its own
    move, then its impact), which :meth:`step` runs with caching off; a vehicle's own lane update
    at the end of its move records the projections it computes (:meth:`note`). From then until
    the next :meth:`step`, through the decision phase, nothing moves, so a projection computed
    once is the value highway-env would compute again. Each entry pins the lane and object it
    was computed for, so their ``id()`` cannot be recycled while it lives.
    """

    _coords: dict | None = None
    """``{(id(lane), id(object)): (s, lateral)}``; cleared at every :meth:`step`."""
    _pins: list | None = None
    """The ``(lane, object)`` of every :attr:`_coords` entry, alive while it is: their ids cannot be reused."""
    _moving: bool = False
    """True while vehicles move inside :meth:`step`: projections are not cached then."""
    _matched: dict | None = None
    """During :meth:`act`: per query lane index, the ``(s_v, object)`` pairs stock's scan would see."""
    _members: dict | None = None
    """During :meth:`act`: per lane index, :meth:`_on_lane`'s answer."""
    _listed: tuple | None = None
    """During :meth:`act`, once asked: :meth:`_list_objects`' answer."""
    _directions: dict | None = None
    """During :meth:`act`: ``{id(object): (direction, velocity)}`` (see :meth:`kinematics_of`)."""

    def __getstate__(self) -> dict:
        """Copies and pickles start with empty caches (their keys are the originals' ids)."""
        state = dict(self.__dict__)
        for name in ("_coords", "_pins", "_matched", "_members", "_listed", "_directions", "_moving"):
            state.pop(name, None)
        return state

    def forget(self) -> None:
        """Drop every cached projection: call it whenever positions may have changed outside :meth:`step`."""
        self._coords = self._pins = None

    def act(self) -> None:
        self._matched, self._members, self._directions = {}, {}, {}
        try:
            super().act()
        finally:
            self._matched = self._members = self._listed = self._directions = None

    def step(self, dt: float) -> None:
        self._coords = self._pins = None
        self._moving = True
        try:
            for vehicle in self.vehicles:
                vehicle.step(dt)
        finally:
            self._moving = False
        resolve_contacts(self.vehicles, self.objects, dt)

    def lane_coordinates(self, lane, obj) -> tuple[float, float]:
        """``lane.local_coordinates(obj.position)``, computed once between two moves."""
        if self._moving:
            return lane.local_coordinates(obj.position)
        return self._local(lane, obj)

    def note(self, lane, obj) -> tuple[float, float]:
        """``lane.local_coordinates(obj.position)`` for a vehicle that has just made its move, kept."""
        return self._local(lane, obj)

    def _local(self, lane, obj) -> tuple[float, float]:
        coords = self._coords
        if coords is None:
            coords = self._coords = {}
            self._pins = []
        key = (id(lane), id(obj))
        hit = coords.get(key)
        if hit is None:
            hit = coords[key] = lane.local_coordinates(obj.position)
            self._pins.append((lane, obj))
        return hit

    def kinematics_of(self, obj) -> tuple[np.ndarray, np.ndarray]:
        """``(obj.direction, obj.speed * obj.direction)``, once per decision phase: headings and
        speeds change only when vehicles step. Outside :meth:`act`, computed afresh."""
        cache = self._directions
        if cache is None:
            direction = obj.direction
            return direction, obj.speed * direction
        hit = cache.get(id(obj))
        if hit is None:
            direction = obj.direction
            hit = cache[id(obj)] = (direction, obj.speed * direction)
        return hit

    def neighbour_vehicles(self, vehicle, lane_index=None):
        if self._matched is None:  # outside the decision phase: stock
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

    def _candidates(self, lane_index, lane) -> list:
        """Every object stock's scan matches on ``lane_index``, with its offset coordinate, in order.

        Stock takes, for each object in order, the first lane of (this lane, then its connected
        lanes) the object is on; :meth:`_on_lane` answers "is it on that lane" once per lane.
        """
        matched = self._matched.get(lane_index)
        if matched is not None:
            return matched
        connected = self.neighbour_vehicles_connected_lanes
        if isinstance(self.network, FastRoadNetwork):
            searches = self.network.searches(lane_index, lane, connected)
        else:
            lanes = [(lane, 0, lane_index)] + (
                connected_lanes(self.network.graph, lane_index, lane) if connected else []
            )
            searches = [(search, offset, index, None) for search, offset, index in reversed(lanes)]
        objects, points = self._listed or self._list_objects()
        found = {}
        for search_lane, offset, index, geometry in searches:  # reversed: the first lane an object is on wins
            for k, s_v in self._on_lane(index, search_lane, geometry, objects, points):
                found[k] = s_v + offset
        matched = self._matched[lane_index] = [(found[k], objects[k]) for k in sorted(found)]
        return matched

    def _list_objects(self) -> tuple[list, list]:
        """What stock's neighbour scan iterates: vehicles then objects, without landmarks (stock
        skips them); and their positions as float pairs, for the broad phase. Once per phase."""
        objects = [v for v in self.vehicles + self.objects if not _is_landmark(type(v))]
        self._listed = (objects, [v.position.tolist() for v in objects])
        return self._listed

    def _on_lane(self, index, lane, geometry, objects: list, points: list) -> list[tuple[int, float]]:
        """``(position in objects, s)`` of the listed objects on ``lane`` by stock's test (margin 1 m),
        once per lane and phase.

        An object that :func:`maybe_on` rules out with the lane's ``geometry`` is not projected onto
        the lane at all.
        """
        hit = self._members.get(index)
        if hit is not None:
            return hit
        near = geometry.near if geometry is not None else None
        hit = self._members[index] = []
        for k in range(len(objects)) if near is None else maybe_on(near, points, 1.0):
            v = objects[k]
            s_v, lat_v = self._local(lane, v)
            if on_lane(geometry, lane, v.position, s_v, lat_v, 1):
                hit.append((k, s_v))
        return hit


@functools.cache
def _is_landmark(cls: type) -> bool:
    """``isinstance(v, Landmark)`` by class, once per class (an ABC's check is a slow path)."""
    return issubclass(cls, Landmark)
