"""Vehicles' routes as World lanes on a SUMO network, and the ego's target lane carried across edges.

SUMO gives each vehicle a route of edges; which lanes it drives follows from
SUMO's connections. A route here is the World's :attr:`~drive_il.sim.world.World.routes`
entry: the lane the vehicle steers to, then, edge after edge of its route, the
lane it will be on next: the lane its connection leads to (through the
junction's internal lane where the network has them). Where the vehicle's lane
has no connection onto the next edge of its route (an acceleration lane, a lane
that turns elsewhere), SUMO's lane-change model moves it before the lane ends
(its *best lanes*), so the route goes on from the nearest lane of the same edge
that connects: that next entry is then not a successor of the one before, as a
highway-env roundabout's entry lane joins the ring part-way along.

Everything here is pure Python over the network's static links, so it is cached
per network (:class:`RouteTable`): a decision costs a dictionary look-up per
vehicle, and equal inputs give equal routes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from drive_il.sim.sumo_net import RoadNetwork

ROUTE_LANES = 6
"""Lanes beyond a vehicle's own that a route lists (a junction crossing is up to three: in, inside, out)."""


def _route_position(network: RoadNetwork, lane: int, edges: tuple[str, ...], start: int) -> int | None:
    """Index in ``edges`` of the last normal edge the vehicle has reached on ``lane`` (None: not on its route).

    A normal lane's own edge, searched from SUMO's route index ``start`` on; for an internal lane, the
    edge before the one its connection leads onto.
    """
    if network.is_internal(lane):
        links = network.links[lane]
        if not links:
            return None
        after = _find(edges, links[0][1], start)
        return None if after is None or after == 0 else after - 1
    return _find(edges, network.lanes[lane].segment, start)


def _find(edges: tuple[str, ...], edge: str, start: int) -> int | None:
    for k in (*range(max(start, 0), len(edges)), *range(min(max(start, 0), len(edges)))):
        if edges[k] == edge:
            return k
    return None


def next_lane_onto(network: RoadNetwork, lane: int, edge: str) -> int | None:
    """The lane a vehicle on ``lane`` takes towards ``edge``: its own connection there, else the connection
    of the nearest lane of its edge that has one (the lane SUMO makes it change to); None if none does.

    Ties between a lane to the left and one to the right go to the left (lower index), fixed so that
    routes are deterministic.
    """
    own = [nxt for nxt, to in network.links[lane] if to == edge]
    if own:
        return own[0]
    here = network.lanes[lane]
    siblings = sorted(
        (i for i in network.edge_lanes[here.segment] if i != lane),
        key=lambda i: (abs(network.lanes[i].index_in_segment - here.index_in_segment),
                       network.lanes[i].index_in_segment),
    )  # fmt: skip
    for sibling in siblings:
        found = [nxt for nxt, to in network.links[sibling] if to == edge]
        if found:
            return found[0]
    return None


def route_lanes(
    network: RoadNetwork, lane: int, edges: tuple[str, ...], route_index: int, max_lanes: int = ROUTE_LANES
) -> tuple[int, ...]:
    """The lanes a vehicle steering to ``lane`` drives along its route ``edges`` (see the module docstring).

    ``route_index`` is SUMO's index of the vehicle's edge in ``edges`` (where to look first when an edge
    repeats). At most ``max_lanes`` lanes follow the first; ``()`` when ``lane`` is not a lane of the World.
    """
    if lane < 0:
        return ()
    k = _route_position(network, lane, edges, route_index)
    route = [lane]
    if k is None:
        return tuple(route)
    current = lane
    while len(route) <= max_lanes:
        if network.is_internal(current):
            links = network.links[current]
            following = links[0][0] if links else None
        else:
            following = next_lane_onto(network, current, edges[k + 1]) if k + 1 < len(edges) else None
        if following is None:
            break
        if not network.is_internal(following):
            k += 1
        route.append(following)
        current = following
    return tuple(route)


@dataclass
class RouteTable:
    """:func:`route_lanes` per ``(lane, route edges, route index)``, computed once per network."""

    network: RoadNetwork
    max_lanes: int = ROUTE_LANES
    _known: dict[tuple[int, tuple[str, ...], int], tuple[int, ...]] = field(default_factory=dict)

    def route(self, lane: int, edges: tuple[str, ...], route_index: int) -> tuple[int, ...]:
        key = (lane, edges, route_index)
        found = self._known.get(key)
        if found is None:
            found = self._known[key] = route_lanes(self.network, lane, edges, route_index, self.max_lanes)
        return found


def carried_lane_index(network: RoadNetwork, old_lane: int, target_index: int, new_lane: int) -> int:
    """The lane index (in ``new_lane``'s edge) a meta-action ego keeps steering to after changing edge.

    highway-env's ``MDPVehicle`` follows the road: when its lane ends it takes the next road's lane
    its route leads to. The SUMO ego's target is an index within its edge, so on a new edge it is
    remapped the same way: the lane the old target lane connects to on the new edge (through an
    internal lane too), else the ego's new lane shifted by the change it was making, clipped to the
    edge. Without this a ramp's only lane (index 0) would become the main road's leftmost lane.
    """
    old, new = network.lanes[old_lane], network.lanes[new_lane]
    count = len(network.edge_lanes[new.segment])
    by_index = {network.lanes[i].index_in_segment: i for i in network.edge_lanes[old.segment]}
    target = by_index.get(target_index, old_lane)
    frontier = [target]
    for _ in range(3):  # a short internal lane may be passed within one SUMO step
        reached = [nxt for lane in frontier for nxt, _ in network.links[lane]]
        hit = [i for i in reached if network.lanes[i].segment == new.segment]
        if hit:
            return network.lanes[hit[0]].index_in_segment
        frontier = [i for i in reached if network.is_internal(i)]
    shifted = new.index_in_segment + (target_index - old.index_in_segment)
    return min(max(shifted, 0), count - 1)
