"""``/foxglove/scene``: the drive as Foxglove draws it (vehicles as cubes, the ego's plan, lane lines).

highway-env's y axis points to the right of the road (screen convention); Foxglove's frame is
right-handed with y to the left, so y and headings are mirrored here, for display only.
"""

from __future__ import annotations

import math

import numpy as np
from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.LinePrimitive_pb2 import LinePrimitive
from foxglove_schemas_protobuf.Point3_pb2 import Point3
from foxglove_schemas_protobuf.Pose_pb2 import Pose
from foxglove_schemas_protobuf.Quaternion_pb2 import Quaternion
from foxglove_schemas_protobuf.SceneEntityDeletion_pb2 import SceneEntityDeletion
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from foxglove_schemas_protobuf.Vector3_pb2 import Vector3

from drive_il.sim.world import EGO_INDEX, Lane, World

FRAME = "map"
EGO_FRAME = "ego"
"""The ego's frame (``/foxglove/ego``): Foxglove's 3D panel follows it (``foxglove/drive_il.json``)."""
VEHICLE_HEIGHT_M = 1.5
COLORS = {
    "ego_student": Color(r=0.15, g=0.45, b=0.95, a=1.0),
    "ego_expert": Color(r=0.95, g=0.55, b=0.1, a=1.0),
    "other": Color(r=0.6, g=0.6, b=0.6, a=1.0),
    "crashed": Color(r=0.9, g=0.1, b=0.1, a=1.0),
    "plan": Color(r=0.1, g=0.8, b=0.3, a=1.0),
    "lane": Color(r=1.0, g=1.0, b=1.0, a=0.5),
}


def _pose(x: float, y: float, heading: float, z: float = 0.0) -> Pose:
    yaw = -heading
    return Pose(
        position=Vector3(x=x, y=-y, z=z),
        orientation=Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2)),
    )


def _line(points: np.ndarray, color: Color, thickness: float) -> LinePrimitive:
    return LinePrimitive(
        type=LinePrimitive.LINE_STRIP,
        pose=_pose(0.0, 0.0, 0.0),
        thickness=thickness,
        scale_invariant=False,
        points=[Point3(x=float(x), y=-float(y), z=0.05) for x, y in points],
        color=color,
    )


def lane_lines(lanes: tuple[Lane, ...]) -> list[LinePrimitive]:
    """Both edges of every lane, sampled along its centre line."""
    out = []
    for lane in lanes:
        c = lane.centerline_m
        direction = np.gradient(c, axis=0)
        normal = np.stack([-direction[:, 1], direction[:, 0]], axis=1)
        normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-9)
        for side in (-0.5, 0.5):
            out.append(_line(c + side * lane.width_m * normal, COLORS["lane"], 0.1))
    return out


def scene_update(
    world: World,
    *,
    log_time_ns: int,
    expert_drives: bool,
    plan_path_m: np.ndarray | None,
    lanes_now: bool,
    lifetime_ns: int = 0,
) -> SceneUpdate:
    """One step's scene. ``lanes_now`` marks an episode's first step: it first deletes every entity of the
    episode before, then draws the lanes (which live until then). Vehicles and the plan live ``lifetime_ns``
    (0: until replaced), so a plan the expert did not make this step, or a scene a seek jumped past, is gone.
    """
    v = world.vehicles
    update = SceneUpdate()
    if lanes_now:
        gone = update.deletions.add(type=SceneEntityDeletion.ALL)
        gone.timestamp.seconds, gone.timestamp.nanos = divmod(log_time_ns, 1_000_000_000)
    entity = update.entities.add(frame_id=FRAME, id="vehicles")
    entity.timestamp.seconds, entity.timestamp.nanos = divmod(log_time_ns, 1_000_000_000)
    entity.lifetime.seconds, entity.lifetime.nanos = divmod(lifetime_ns, 1_000_000_000)
    yaw = -v.heading_rad
    qz, qw = np.sin(yaw / 2).tolist(), np.cos(yaw / 2).tolist()
    xs, ys = v.position_m[:, 0].tolist(), (-v.position_m[:, 1]).tolist()
    lengths, widths, crashed = v.length_m.tolist(), v.width_m.tolist(), v.crashed.tolist()
    ego_role = "ego_expert" if expert_drives else "ego_student"
    for i in range(len(v)):
        cube = entity.cubes.add()  # filled in place: far cheaper than building sub-messages
        cube.pose.position.x, cube.pose.position.y, cube.pose.position.z = xs[i], ys[i], 0.75
        cube.pose.orientation.z, cube.pose.orientation.w = qz[i], qw[i]
        cube.size.x, cube.size.y, cube.size.z = lengths[i], widths[i], VEHICLE_HEIGHT_M
        role = "crashed" if crashed[i] else (ego_role if i == EGO_INDEX else "other")
        cube.color.CopyFrom(COLORS[role])
    stamp = entity.timestamp
    if plan_path_m is not None:
        update.entities.add(timestamp=stamp, lifetime=entity.lifetime, frame_id=FRAME, id="plan",
                            lines=[_line(plan_path_m, COLORS["plan"], 0.3)])  # fmt: skip
    if lanes_now:
        update.entities.add(timestamp=stamp, frame_id=FRAME, id="lanes", lines=lane_lines(world.lanes))
    return update


def ego_transform(world: World, *, log_time_ns: int) -> FrameTransform:
    """``map`` to ``ego``: the ego's pose, mirrored like the scene, so a 3D panel can follow the ego."""
    v = world.vehicles
    x, y = (float(c) for c in v.position_m[EGO_INDEX])
    pose = _pose(x, y, float(v.heading_rad[EGO_INDEX]))
    out = FrameTransform(parent_frame_id=FRAME, child_frame_id=EGO_FRAME, translation=pose.position,
                         rotation=pose.orientation)  # fmt: skip
    out.timestamp.seconds, out.timestamp.nanos = divmod(log_time_ns, 1_000_000_000)
    return out
