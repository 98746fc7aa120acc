"""SUMO's subscription results as a World: per-vehicle arrays, privileged parameters, a raster view.

Static attributes (size, car-following parameters, speed factor) are read once
per vehicle when it departs (:class:`VehicleCache`); the moving state comes from
the vehicle subscriptions at each decision. SUMO reports a vehicle at its front
bumper; the World wants centres, so positions and lane positions are moved back
half a length.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import libsumo
import numpy as np
from libsumo import constants as tc

from drive_il.sim.sumo_ego import EgoState, MetaTargets
from drive_il.sim.sumo_net import RoadNetwork, mirror
from drive_il.sim.sumo_routes import RouteTable
from drive_il.sim.world import IDMParameters, VehicleStates

IDM_MODELS = frozenset({"IDM", "IDMM", "EIDM"})
IDM_DEFAULT_DELTA = 4.0


def idm_deltas(route_files: tuple[str, ...]) -> dict[str, float]:
    """vType id -> IDM exponent, for the types whose car-following model is IDM (others are absent).

    libsumo exposes accel, decel, tau and minGap but not the model or its exponent, so they are read
    from the route files (attribute form ``carFollowModel="IDM"`` or a ``<carFollowing-IDM>`` child).
    """
    out = {}
    for path in route_files:
        for vtype in ET.parse(path).getroot().iter("vType"):
            model, delta = vtype.get("carFollowModel"), vtype.get("delta")
            for child in vtype:
                if child.tag.startswith("carFollowing-"):
                    model, delta = child.tag.removeprefix("carFollowing-"), child.get("delta", delta)
            if model in IDM_MODELS:
                out[vtype.get("id")] = float(delta) if delta is not None else IDM_DEFAULT_DELTA
    return out


@dataclass
class VehicleCache:
    """Per-vehicle constants, read once when a vehicle first appears, and stable integer ids."""

    deltas: dict[str, float] = field(default_factory=dict)
    int_id: dict[str, int] = field(default_factory=dict)
    length_m: dict[str, float] = field(default_factory=dict)
    width_m: dict[str, float] = field(default_factory=dict)
    decel_mps2: dict[str, float] = field(default_factory=dict)
    params: dict[str, tuple[float, ...]] = field(default_factory=dict)
    """(max speed, speed factor, accel, decel, emergency decel, tau, min gap, delta)."""
    route: dict[str, tuple[str, ...]] = field(default_factory=dict)
    """The edges of each vehicle's route, read once when it departs (a vehicle SUMO reroutes later keeps these)."""
    present: set[str] = field(default_factory=set)

    def add(self, vid: str) -> None:
        self.present.add(vid)
        if vid in self.int_id:
            return
        v = libsumo.vehicle
        self.int_id[vid] = len(self.int_id)
        self.length_m[vid], self.width_m[vid] = v.getLength(vid), v.getWidth(vid)
        self.decel_mps2[vid] = v.getDecel(vid)
        self.route[vid] = tuple(v.getRoute(vid))
        delta = self.deltas.get(v.getTypeID(vid), math.nan)
        self.params[vid] = (v.getMaxSpeed(vid), v.getSpeedFactor(vid), v.getAccel(vid), v.getDecel(vid),
                            v.getEmergencyDecel(vid), v.getTau(vid), v.getMinGap(vid), delta)  # fmt: skip


def row_order(results: dict[str, dict[int, object]], cache: VehicleCache, ego_id: str) -> list[str]:
    """SUMO ids in World row order: the ego, then the others by the order they appeared."""
    return [ego_id, *sorted((v for v in results if v != ego_id), key=cache.int_id.__getitem__)]


def vehicle_routes(
    results: dict[str, dict[int, object]], states: VehicleStates, *, cache: VehicleCache, table: RouteTable,
    ego_id: str,
) -> tuple[tuple[int, ...], ...]:  # fmt: skip
    """Each row's route (:func:`~drive_il.sim.sumo_routes.route_lanes`) from the lane it steers to.

    The lane is the World's (the ego's target lane where it has one); SUMO's route index comes with
    the subscription, the route's edges from the cache, so this makes no libsumo call.
    """
    steer = np.where(states.target_lane_id >= 0, states.target_lane_id, states.lane_id)
    return tuple(
        table.route(int(lane), cache.route[vid], int(results[vid][tc.VAR_ROUTE_INDEX]))
        for vid, lane in zip(row_order(results, cache, ego_id), steer, strict=True)
    )


def vehicle_states(
    results: dict[str, dict[int, object]],
    *,
    cache: VehicleCache,
    network: RoadNetwork,
    ego_id: str,
    ego: EgoState | None,
    ego_lane: int,
    ego_targets: MetaTargets | None,
    crashed: bool,
    on_road: bool,
) -> VehicleStates:
    """Every subscribed vehicle, ego first, others by the order they appeared.

    ``ego`` is the externally driven ego's own state (None when SUMO drives it: then its row is
    read like any other vehicle's). ``ego_targets`` are its meta-action targets, if any.
    """
    ids = row_order(results, cache, ego_id)
    rows = [results[v] for v in ids]
    n = len(ids)
    front = mirror(np.array([r[tc.VAR_POSITION] for r in rows], np.float64).reshape(n, 2))
    heading = np.radians([r[tc.VAR_ANGLE] for r in rows]) - math.pi / 2
    speed = np.array([r[tc.VAR_SPEED] for r in rows], np.float64)
    length = np.array([cache.length_m[v] for v in ids])
    centre = front - 0.5 * length[:, None] * np.stack([np.cos(heading), np.sin(heading)], 1)
    lane = np.array([network.lane_ids.get(r[tc.VAR_LANE_ID], -1) for r in rows], np.int32)
    s_along = np.array([r[tc.VAR_LANEPOSITION] for r in rows], np.float64) - 0.5 * length
    lateral = -np.array([r[tc.VAR_LANEPOSITION_LAT] for r in rows], np.float64)
    target_lane = np.full(n, -1, np.int32)
    if ego is not None:
        centre[0], heading[0], speed[0], lane[0] = (
            (ego.x_m, ego.y_m),
            ego.heading_rad,
            ego.speed_mps,
            ego_lane,
        )
        s_along[0], lateral[0], _ = network.geometry[ego_lane].project(centre[0])
    if ego_targets is not None and ego is not None:
        segment = network.lanes[ego_lane].segment
        matches = [
            i
            for i in network.edge_lanes[segment]
            if network.lanes[i].index_in_segment == ego_targets.lane_index
        ]
        target_lane[0] = matches[0] if matches else ego_lane
    lane_heading = np.array(
        [
            network.geometry[k].heading_at(s) if k >= 0 else h
            for k, s, h in zip(lane, s_along, heading, strict=True)
        ],
        np.float64,
    )
    limit = np.array([network.lanes[k].speed_limit_mps if k >= 0 else math.inf for k in lane])
    p = np.array([cache.params[v] for v in ids], np.float64).reshape(n, 8)
    desired = np.minimum(p[:, 0], p[:, 1] * limit)
    nan = np.full(n, np.nan)
    idm = IDMParameters(
        desired_speed_mps=desired, comfort_accel_mps2=p[:, 2], time_headway_s=p[:, 5], min_gap_m=p[:, 6] + length,
        max_accel_mps2=p[:, 4], comfort_decel_mps2=p[:, 3], delta=p[:, 7], politeness=nan.copy(),
        lane_change_min_gain_mps2=nan.copy(), lane_change_max_braking_mps2=nan.copy(),
    )  # fmt: skip
    target_speed = desired.copy()
    if ego is not None:  # a policy drives the ego: no model parameters of its own
        idm = IDMParameters(
            **{k: np.where(np.arange(n) == 0, np.nan, getattr(idm, k)) for k in idm.__dataclass_fields__}
        )
        target_speed[0] = ego_targets.speed_mps if ego_targets is not None else math.nan
    crashed_rows = np.zeros(n, bool)
    crashed_rows[0] = crashed
    on_road_rows = np.ones(n, bool)
    on_road_rows[0] = on_road
    return VehicleStates(
        id=np.array([cache.int_id[v] for v in ids], np.int64), position_m=centre, heading_rad=heading,
        speed_mps=speed, length_m=length, width_m=np.array([cache.width_m[v] for v in ids]), lane_id=lane,
        lane_longitudinal_m=s_along, lateral_offset_m=lateral, lane_heading_rad=lane_heading,
        target_lane_id=target_lane, target_speed_mps=target_speed, crashed=crashed_rows, on_road=on_road_rows, idm=idm,
    )  # fmt: skip


RENDER_WINDOW_M = (240.0, 60.0)
RENDER_PX_PER_M = 4.0


def render_world(world, network: RoadNetwork) -> np.ndarray:
    """A top-down RGB raster around the ego: lanes grey, traffic blue, the ego green (red when crashed)."""
    from PIL import Image, ImageDraw

    w_m, h_m = RENDER_WINDOW_M
    k = RENDER_PX_PER_M
    size = (int(w_m * k), int(h_m * k))
    image = Image.new("RGB", size, (30, 110, 40))
    draw = ImageDraw.Draw(image)
    origin = world.vehicles.position_m[0] - np.array([w_m / 2, h_m / 2])

    def px(points: np.ndarray) -> list[tuple[float, float]]:
        return [tuple(p) for p in ((points - origin) * k)]

    for lane in network.lanes:
        draw.line(px(lane.centerline_m), fill=(90, 90, 90), width=max(1, int(lane.width_m * k)))
    v = world.vehicles
    for i in range(len(v)):
        c, s = math.cos(v.heading_rad[i]), math.sin(v.heading_rad[i])
        hl, hw = v.length_m[i] / 2, v.width_m[i] / 2
        corners = v.position_m[i] + np.array([[c * dx - s * dy, s * dx + c * dy] for dx, dy in
                                               ((hl, hw), (hl, -hw), (-hl, -hw), (-hl, hw))])  # fmt: skip
        colour = ((220, 40, 40) if v.crashed[0] else (60, 220, 60)) if i == 0 else (70, 110, 230)
        draw.polygon(px(corners), fill=colour)
    return np.asarray(image, dtype=np.uint8)
