"""The fast engine's road network: a pruned closest-lane search, and per-network lane facts kept."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from highway_env.road.road import RoadNetwork

from drive_il.sim.fast.geometry import MARGIN_M, LaneGeometry, box_distance, box_reach, distance_with_heading

if TYPE_CHECKING:
    from drive_il.sim.fast.road import FastRoad

CLOSE_M = 1.75
"""How close to the lane it was on a vehicle must stay for the closest-lane search to look at that
lane's neighbourhood only [m]: under half of highway-env's 4 m lane spacing, so that a vehicle
well inside its lane looks at its lane alone; a vehicle farther off (mid lane change) scans all."""


@dataclass(eq=False)
class NetworkGeometry:
    """What the fast engine knows about one network's lanes; each answer is computed when first asked.

    Attributes:
        rows: every lane's :class:`LaneGeometry`, in graph order.
        by_index: the same, by lane index.
        close: :meth:`FastRoadNetwork._close_to`'s answers, by lane index.
        searches: :meth:`FastRoadNetwork.searches`' answers, by lane index and mode.
    """

    rows: list[LaneGeometry]
    by_index: dict
    close: dict = field(default_factory=dict)
    searches: dict = field(default_factory=dict)


class FastRoadNetwork(RoadNetwork):
    """``RoadNetwork`` whose closest-lane query prunes lanes by a cheap lower bound."""

    _geometry: NetworkGeometry | None = None
    """Built on first use: highway-env builds a new network at every reset and adds no lanes to
    one during an episode."""

    def geometry(self) -> NetworkGeometry:
        if self._geometry is None:
            rows = [
                LaneGeometry.of((_from, _to, _id), lane)
                for _from, to_dict in self.graph.items()
                for _to, lanes in to_dict.items()
                for _id, lane in enumerate(lanes)
            ]
            self._geometry = NetworkGeometry(rows, {g.index: g for g in rows})
        return self._geometry

    def get_closest_lane_index(
        self,
        position: np.ndarray,
        heading: float | None = None,
        *,
        hint=None,
        road: FastRoad | None = None,
        obj=None,
    ):
        """Stock's ``indexes[argmin(distances)]`` over every lane in graph order (first minimum wins).

        With ``hint``, ``road`` and ``obj``, see :meth:`closest`; without, every lane is looked at.
        """
        g = self.closest(position, heading, hint, road, obj)
        return super().get_closest_lane_index(position, heading) if g is None else g.index

    def closest(self, position, heading, hint, road: FastRoad | None, obj) -> LaneGeometry | None:
        """The closest lane's geometry as stock's ``get_closest_lane_index`` finds it; None where a
        distance is NaN (stock's argmin rules then, not ours).

        A lane whose box is farther than the best exact distance so far cannot be that minimum,
        so it is skipped; ``hint`` (the lane the vehicle was on) is evaluated first to make the
        best small, and when it is within :data:`CLOSE_M`, only the lanes that can come that close
        to it are looked at (:meth:`_close_to`). With ``road`` and ``obj`` (the vehicle at
        ``position``, just moved), the projections come from and go to ``road``'s cache.
        """
        known = self.geometry()
        rows = known.rows
        hinted = known.by_index.get(hint)
        hint_d = None if hinted is None else _distance(hinted, position, heading, road, obj)
        bound = math.inf if hint_d is None else hint_d
        if bound <= CLOSE_M and hinted.box is not None and hinted.stock_distance:
            rows = self._close_to(hinted)
            if len(rows) == 1:  # hinted alone, and hint_d is no NaN
                return hinted
        px, py = float(position[0]), float(position[1])
        best, best_d = None, math.inf
        for g in rows:
            if g is hinted:
                d = hint_d
            elif g.box is not None and box_distance(g.box, px, py) > bound + MARGIN_M:
                continue
            else:
                d = _distance(g, position, heading, road, obj)
            if d != d:
                return None
            if best is None or d < best_d:
                best, best_d = g, d
                bound = min(bound, d)
        return best

    def _close_to(self, hinted: LaneGeometry) -> list[LaneGeometry]:
        """The lanes, in graph order, that :meth:`get_closest_lane_index` may not skip at a point
        within :data:`CLOSE_M` of ``hinted`` (by its lane distance); once per lane and network.

        Such a point lies within ``CLOSE_M`` plus the lane's pad of its box (:func:`box_reach`), so
        a lane whose box is farther than ``CLOSE_M`` from all of that region is skipped there anyway.
        """
        answers = self.geometry().close
        close = answers.get(hinted.index)
        if close is None:
            close = answers[hinted.index] = [
                g
                for g in self.geometry().rows
                if g is hinted
                or g.box is None
                or box_reach(hinted.box, CLOSE_M + hinted.box[4], g.box) <= CLOSE_M + 2 * MARGIN_M
            ]
        return close

    def searches(self, lane_index, lane, connected: bool) -> tuple:
        """The (lane, offset, index, geometry) that stock ``neighbour_vehicles`` searches for
        ``lane_index`` - that lane, then in connected-lanes mode its connected lanes - in *reverse*
        order (the way :meth:`FastRoad._candidates` reads them); once per lane, mode and network."""
        known = self.geometry()
        hit = known.searches.get((lane_index, connected))
        if hit is None:
            lanes = [(lane, 0, lane_index)] + (
                connected_lanes(self.graph, lane_index, lane) if connected else []
            )
            hit = known.searches[(lane_index, connected)] = tuple(
                (search, offset, index, known.by_index.get(index))
                for search, offset, index in reversed(lanes)
            )
        return hit


def _distance(g: LaneGeometry, position, heading, road: FastRoad | None, obj) -> float:
    """``g.lane.distance_with_heading(position, heading)``; with ``road``, from (and into) its cache
    of ``obj``'s projections (``obj`` being at ``position``)."""
    if road is not None and g.stock_distance:
        s, r = road.note(g.lane, obj)
        return distance_with_heading(g.lane, s, r, heading)
    return g.lane.distance_with_heading(position, heading)


def connected_lanes(graph: dict, lane_index, lane) -> list:
    """The (lane, offset, index) that stock ``neighbour_vehicles`` searches beside ``lane`` in
    connected-lanes mode (the next lanes, then the previous ones), in its order."""
    out = []
    _from, _to, _id = lane_index
    for next_to, next_lanes in graph.get(_to, {}).items():
        if _id < len(next_lanes):
            out.append((next_lanes[_id], lane.length, (_to, next_to, _id)))
        elif next_lanes:
            out.append((next_lanes[0], lane.length, (_to, next_to, 0)))
    for prev_from, to_dict in graph.items():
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
