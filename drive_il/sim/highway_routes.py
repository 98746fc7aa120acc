"""The ego's destination on a highway-env road (``road.ego_destination``): checked, then planned at each reset.

highway-env's controlled vehicles follow a route of road segments (``ControlledVehicle.route``,
planned by ``plan_route_to``): at the end of each lane they switch to the next road of the route.
The environments plan one for their traffic (an exit's vehicles go on to its far end) but most
leave the ego's empty. Planning it here is what makes the ego's route known (``World.routes[0]``,
which the expert reads) and measurable (:class:`~drive_il.sim.route_lanes.RouteTracker`).
"""

from __future__ import annotations

import gymnasium as gym
from highway_env.vehicle.controller import ControlledVehicle

from drive_il.errors import BackendError

FIELD = "road.ego_destination"


def network_nodes(graph: dict) -> set[str]:
    """Every node of a highway-env road graph: where a road starts or ends."""
    return set(graph) | {end for ends in graph.values() for end in ends}


def destination_problem(env, destination: str) -> str | None:
    """Why the ego of the freshly reset ``env`` cannot be routed to ``destination`` (None when it can)."""
    network = env.road.network
    nodes = network_nodes(network.graph)
    if destination not in nodes:
        return f"no node {destination!r} in the road network (its nodes: {', '.join(sorted(nodes))})"
    ego = env.vehicle
    if not isinstance(ego, ControlledVehicle):
        return "needs action.space: discrete_meta (highway-env routes only its controlled vehicles)"
    start = ego.lane_index[1]
    if start != destination and not network.shortest_path(start, destination):
        return (
            f"no road leads from the ego's lane {'->'.join(map(str, ego.lane_index[:2]))} to {destination!r}"
        )
    return None


def check_destination(env_id: str, config: dict, destination: str) -> list[tuple[str, str]]:
    """``(field, message)`` problems of ``destination`` in environment ``env_id`` built with ``config``
    and reset once (the network is the environment's own; these build the same one at every reset)."""
    env = gym.make(env_id, config=config)
    try:
        env.unwrapped.reset(seed=0)
        problem = destination_problem(env.unwrapped, destination)
    finally:
        env.close()
    return [] if problem is None else [(FIELD, f"{env_id}: {problem}")]


def plan_ego_route(env, destination: str | None) -> tuple[str, ...]:
    """Route the ego of the freshly reset ``env`` to ``destination`` with highway-env's ``plan_route_to``.

    Returns the route's road segments in drive-il's naming (``"1->2"``, as :class:`~drive_il.sim.world.Lane`
    segments are named), the ego's own first; nothing, and no route planned, without a destination.
    """
    if destination is None:
        return ()
    problem = destination_problem(env, destination)
    if problem is not None:
        raise BackendError(f"{FIELD}: {problem}")
    env.vehicle.plan_route_to(destination)
    return tuple(f"{start}->{end}" for start, end, _ in env.vehicle.route)
