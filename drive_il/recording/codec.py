"""Conversions between drive-il types and their log messages (:mod:`.schema`), both ways."""

from __future__ import annotations

import math
from dataclasses import fields

import numpy as np

from drive_il.experts.planner import Plan
from drive_il.recording.schema import VEHICLE_COLUMNS, message_class
from drive_il.sim.actions import Action, ActionSpace, ContinuousAction, MetaAction
from drive_il.sim.world import IDMParameters, Lane, VehicleStates, World

_IDM_FIELDS = tuple(f.name for f in fields(IDMParameters))
_DTYPES = {"int64": np.int64, "int32": np.int32, "double": np.float64, "bool": bool}


def world_message(world: World, *, episode: int, physics_step: int = 0):
    """``world`` as a ``World`` message; ``physics_step`` only for a sub-step world (see the schema)."""
    v = world.vehicles
    columns = {
        "id": v.id,
        "x_m": v.position_m[:, 0],
        "y_m": v.position_m[:, 1],
        "heading_rad": v.heading_rad,
        "speed_mps": v.speed_mps,
        "length_m": v.length_m,
        "width_m": v.width_m,
        "lane_id": v.lane_id,
        "lane_longitudinal_m": v.lane_longitudinal_m,
        "lateral_offset_m": v.lateral_offset_m,
        "lane_heading_rad": v.lane_heading_rad,
        "target_lane_id": v.target_lane_id,
        "target_speed_mps": v.target_speed_mps,
        "crashed": v.crashed,
        "on_road": v.on_road,
    }
    columns.update({f"idm_{name}": getattr(v.idm, name) for name in _IDM_FIELDS})
    return message_class("World")(
        episode=episode,
        step=world.step,
        time_s=world.time_s,
        route_lane_ids=[lane for route in world.routes for lane in route],
        route_lengths=[len(route) for route in world.routes],
        physics_step=physics_step,
        **{k: c.tolist() for k, c in columns.items()},
    )


def world_from_message(message, lanes: tuple[Lane, ...]) -> World:
    col = {name: np.asarray(getattr(message, name), dtype=_DTYPES[kind]) for name, kind in VEHICLE_COLUMNS}
    idm = IDMParameters(
        **{name: np.asarray(getattr(message, f"idm_{name}"), np.float64) for name in _IDM_FIELDS}
    )
    vehicles = VehicleStates(
        id=col["id"],
        position_m=np.stack([col["x_m"], col["y_m"]], axis=1),
        heading_rad=col["heading_rad"],
        speed_mps=col["speed_mps"],
        length_m=col["length_m"],
        width_m=col["width_m"],
        lane_id=col["lane_id"],
        lane_longitudinal_m=col["lane_longitudinal_m"],
        lateral_offset_m=col["lateral_offset_m"],
        lane_heading_rad=col["lane_heading_rad"],
        target_lane_id=col["target_lane_id"],
        target_speed_mps=col["target_speed_mps"],
        crashed=col["crashed"],
        on_road=col["on_road"],
        idm=idm,
    )
    flat, lengths = list(message.route_lane_ids), list(message.route_lengths)
    ends = np.cumsum(lengths, dtype=int).tolist()
    routes = tuple(tuple(flat[end - n : end]) for n, end in zip(lengths, ends, strict=True))
    return World(time_s=message.time_s, step=message.step, vehicles=vehicles, lanes=lanes, routes=routes)


def road_message(lanes: tuple[Lane, ...], *, episode: int):
    road = message_class("Road")(episode=episode)
    for lane in lanes:
        road.lanes.add(
            id=lane.id,
            key=lane.key,
            segment=lane.segment,
            index_in_segment=lane.index_in_segment,
            centerline_x_m=lane.centerline_m[:, 0].tolist(),
            centerline_y_m=lane.centerline_m[:, 1].tolist(),
            width_m=lane.width_m,
            speed_limit_mps=lane.speed_limit_mps,
            length_m=lane.length_m,
            successor_ids=list(lane.successor_ids),
            priority=lane.priority,
        )
    return road


def lanes_from_message(message) -> tuple[Lane, ...]:
    return tuple(
        Lane(
            id=lane.id,
            key=lane.key,
            segment=lane.segment,
            index_in_segment=lane.index_in_segment,
            centerline_m=np.stack([np.asarray(lane.centerline_x_m), np.asarray(lane.centerline_y_m)], axis=1),
            width_m=lane.width_m,
            speed_limit_mps=lane.speed_limit_mps,
            length_m=lane.length_m,
            successor_ids=tuple(lane.successor_ids),
            priority=lane.priority,
        )
        for lane in message.lanes
    )


def action_message(action: Action, *, episode: int, step: int):
    if isinstance(action, MetaAction):
        return message_class("Action")(
            episode=episode,
            step=step,
            space=ActionSpace.DISCRETE_META.value,
            meta_action=int(action),
            meta_action_name=action.name,
            acceleration_mps2=math.nan,
            steering_rad=math.nan,
        )
    return message_class("Action")(
        episode=episode,
        step=step,
        space=ActionSpace.CONTINUOUS.value,
        meta_action=-1,
        acceleration_mps2=action.acceleration_mps2,
        steering_rad=action.steering_rad,
    )


def action_from_message(message) -> Action:
    if message.space == ActionSpace.DISCRETE_META.value:
        return MetaAction(message.meta_action)
    return ContinuousAction(message.acceleration_mps2, message.steering_rad)


def plan_message(plan: Plan, *, episode: int, step: int):
    costs = plan.costs.as_dict()
    return message_class("Plan")(
        episode=episode,
        step=step,
        times_s=plan.times_s.tolist(),
        path_x_m=plan.path_m[:, 0].tolist(),
        path_y_m=plan.path_m[:, 1].tolist(),
        speed_mps=plan.speed_mps.tolist(),
        sequence=[a.name for a in plan.sequence],
        cost_names=list(costs),
        cost_values=list(costs.values()),
        total_cost=plan.costs.total,
        candidates=plan.candidates,
        predicted_collision=plan.predicted_collision,
        target_lane=plan.target_lane,
        target_speed_mps=plan.target_speed_mps,
    )
