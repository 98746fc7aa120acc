"""The protobuf schemas of drive-il logs, built in code (no protoc step) and embedded in every file.

Each message type is declared once in :data:`MESSAGES` as ``(field name, type)``
pairs; :func:`message_class` returns the generated class. The writer embeds
each schema's ``FileDescriptorSet`` in the MCAP file, so any MCAP reader decodes
every message with the file alone, without importing drive_il.

Units follow the field names (``_m``, ``_s``, ``_mps``, ``_rad``); arrays of
vehicles are stored column by column (one ``repeated`` field per quantity, row 0
the ego), and bulk float data as little-endian ``bytes`` with an explicit shape.
"""

from __future__ import annotations

import functools

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

SCHEMA_VERSION = 1
"""Bumped whenever a reader of the previous version would misread a file. Fields are only ever
appended to a message (protobuf numbers them in order), so older files stay readable."""

PACKAGE = "drive_il.log"

_T = descriptor_pb2.FieldDescriptorProto
_SCALARS = {
    "double": _T.TYPE_DOUBLE,
    "float": _T.TYPE_FLOAT,
    "int32": _T.TYPE_INT32,
    "int64": _T.TYPE_INT64,
    "uint32": _T.TYPE_UINT32,
    "bool": _T.TYPE_BOOL,
    "string": _T.TYPE_STRING,
    "bytes": _T.TYPE_BYTES,
}

_IDS = [("episode", "uint32"), ("step", "uint32")]

VEHICLE_COLUMNS: tuple[tuple[str, str], ...] = (
    ("id", "int64"),
    ("x_m", "double"),
    ("y_m", "double"),
    ("heading_rad", "double"),
    ("speed_mps", "double"),
    ("length_m", "double"),
    ("width_m", "double"),
    ("lane_id", "int32"),
    ("lane_longitudinal_m", "double"),
    ("lateral_offset_m", "double"),
    ("lane_heading_rad", "double"),
    ("target_lane_id", "int32"),
    ("target_speed_mps", "double"),
    ("crashed", "bool"),
    ("on_road", "bool"),
)
"""Per-vehicle columns of a World message, besides the ``idm_*`` ones."""

MESSAGES: dict[str, list[tuple[str, str]]] = {
    "EpisodeStart": [
        ("episode", "uint32"),
        ("seed", "int64"),
        ("policy", "string"),
        ("round", "int32"),
        ("ego_driver", "string"),
        ("labeler", "string"),
        ("beta", "double"),
        ("scenario_hash", "string"),
    ],
    "EpisodeEnd": [
        ("episode", "uint32"),
        ("steps", "uint32"),
        ("outcome", "string"),
        ("error", "string"),
        ("collided", "bool"),
        ("offroad", "bool"),
        ("mean_speed_mps", "double"),
        ("progress_m", "double"),
        ("episode_return", "double"),
        ("min_ttc_s", "double"),
        ("takeovers", "uint32"),
        ("expert_steps", "uint32"),
    ],
    "Lane": [
        ("id", "int32"),
        ("key", "string"),
        ("segment", "string"),
        ("index_in_segment", "int32"),
        ("centerline_x_m", "repeated double"),
        ("centerline_y_m", "repeated double"),
        ("width_m", "double"),
        ("speed_limit_mps", "double"),
        ("length_m", "double"),
        ("successor_ids", "repeated int32"),
        ("priority", "int32"),
    ],
    "Road": [("episode", "uint32"), ("lanes", "repeated message Lane")],
    "World": [
        *_IDS,
        ("time_s", "double"),
        *[(name, f"repeated {kind}") for name, kind in VEHICLE_COLUMNS],
        *[
            (f"idm_{name}", "repeated double")
            for name in (
                "desired_speed_mps",
                "comfort_accel_mps2",
                "time_headway_s",
                "min_gap_m",
                "max_accel_mps2",
                "comfort_decel_mps2",
                "delta",
                "politeness",
                "lane_change_min_gain_mps2",
                "lane_change_max_braking_mps2",
            )
        ],
        # World.routes, flattened: vehicle k's route is the next route_lengths[k] ids of route_lane_ids
        # (both empty when no route is known)
        ("route_lane_ids", "repeated int32"),
        ("route_lengths", "repeated uint32"),
        # on /drive_il/substep_world: the physics steps run since the decision's world (1 to n - 1,
        # n physics steps per decision); 0 on /drive_il/world
        ("physics_step", "uint32"),
    ],
    "Observation": [
        *_IDS,
        ("data", "bytes"),
        ("shape", "repeated uint32"),
        ("spec_fingerprint", "string"),
    ],
    "Action": [
        *_IDS,
        ("space", "string"),
        ("meta_action", "int32"),
        ("meta_action_name", "string"),
        ("acceleration_mps2", "double"),
        ("steering_rad", "double"),
    ],
    "Control": [
        *_IDS,
        ("driver", "string"),
        ("reason", "string"),
        ("beta", "double"),
        ("round", "int32"),
        ("query", "string"),
    ],
    "Plan": [
        *_IDS,
        ("times_s", "repeated double"),
        ("path_x_m", "repeated double"),
        ("path_y_m", "repeated double"),
        ("speed_mps", "repeated double"),
        ("sequence", "repeated string"),
        ("cost_names", "repeated string"),
        ("cost_values", "repeated double"),
        ("total_cost", "double"),
        ("candidates", "uint32"),
        ("predicted_collision", "bool"),
        ("target_lane", "int32"),
        ("target_speed_mps", "double"),
    ],
    "Reward": [*_IDS, ("reward", "double")],
    "EpisodeSamples": [
        ("episode", "uint32"),
        ("steps", "uint32"),
        ("observation_shape", "repeated uint32"),
        ("observations", "bytes"),
        ("label_meta", "bytes"),
        ("label_continuous", "bytes"),
        ("executed_meta", "bytes"),
        ("executed_continuous", "bytes"),
        ("expert_drove", "bytes"),
        ("weight", "bytes"),
        ("seed", "int64"),
        ("policy", "string"),
        ("round", "int32"),
        ("cost_to_go", "bytes"),
        ("label_collides", "bytes"),
    ],
    "CostToGo": [
        *_IDS,
        ("actions", "repeated string"),
        ("cost", "repeated double"),
        ("rollout_steps", "uint32"),
    ],
}
"""Every drive-il message: ``(name, "[repeated] type")``; ``message X`` refers to another message.

``CostToGo`` is AggreVaTe's estimate at one visited state: for each meta-action, the summed cost
of taking it on a clone of the simulator and letting the expert drive on (``rollout_steps`` in all).

``EpisodeSamples`` repeats, per episode and in one message, exactly the per-step training
columns (observation float32 ``(T, *shape)``, labels int8 ``(T,)`` / float32 ``(T, 2)``,
who drove uint8, weight float32, and AggreVaTe's cost-to-go float32 ``(T, actions)``, NaN
where not estimated, empty when no step of the episode was) so that loading a data set reads one message per
episode instead of several per step.
"""


@functools.cache
def _pool() -> descriptor_pool.DescriptorPool:
    file = descriptor_pb2.FileDescriptorProto(name="drive_il/log.proto", package=PACKAGE, syntax="proto3")
    for name, columns in MESSAGES.items():
        message = file.message_type.add(name=name)
        for number, (field_name, spec) in enumerate(columns, start=1):
            words = spec.split()
            repeated = words[0] == "repeated"
            words = words[1:] if repeated else words
            field = message.field.add(name=field_name, number=number)
            field.label = _T.LABEL_REPEATED if repeated else _T.LABEL_OPTIONAL
            if words[0] == "message":
                field.type = _T.TYPE_MESSAGE
                field.type_name = f".{PACKAGE}.{words[1]}"
            else:
                field.type = _SCALARS[words[0]]
    pool = descriptor_pool.DescriptorPool()
    pool.Add(file)
    return pool


@functools.cache
def message_class(name: str) -> type:
    """The generated protobuf class of the drive-il message ``name``."""
    return message_factory.GetMessageClass(_pool().FindMessageTypeByName(f"{PACKAGE}.{name}"))
