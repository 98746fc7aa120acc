"""Hand-built road networks with an exit, and one-vehicle worlds on them, for the route-lane tests."""

from __future__ import annotations

import numpy as np

from drive_il.sim.world import IDMParameters, Lane, VehicleStates, World

WIDTH_M = 4.0


def straight(lane_id: int, segment: str, index: int, x0: float, length: float, successors=()) -> Lane:
    """A straight lane along +x at ``y = index * WIDTH_M`` from ``x0`` [m]."""
    y = index * WIDTH_M
    return Lane(
        id=lane_id,
        key=f"{segment}:{index}",
        segment=segment,
        index_in_segment=index,
        centerline_m=np.array([[x0, y], [x0 + length, y]]),
        width_m=WIDTH_M,
        speed_limit_mps=30.0,
        length_m=length,
        successor_ids=tuple(successors),
    )


def exit_road(lanes: int = 3) -> tuple[Lane, ...]:
    """``0->1`` (``lanes`` lanes, 400 m), ``1->2`` (one more lane on the right, 100 m), then ``2->3``
    (``lanes`` lanes, 500 m) for the lanes that go on and ``2->x`` (one lane) from the extra lane only:
    ids ``0..lanes-1``, ``lanes..2 lanes``, ``2 lanes + 1..3 lanes``, ``3 lanes + 1``."""
    first = list(range(lanes))
    middle = [lanes + k for k in range(lanes + 1)]
    after = [2 * lanes + 1 + k for k in range(lanes)]
    ramp = 3 * lanes + 1
    out = [straight(first[k], "0->1", k, 0.0, 400.0, (middle[k],)) for k in range(lanes)]
    out += [straight(middle[k], "1->2", k, 400.0, 100.0, (after[k],)) for k in range(lanes)]
    out.append(straight(middle[lanes], "1->2", lanes, 400.0, 100.0, (ramp,)))
    out += [straight(after[k], "2->3", k, 500.0, 500.0) for k in range(lanes)]
    out.append(straight(ramp, "2->x", 0, 500.0, 200.0))
    return tuple(out)


def ego_world(
    lanes: tuple[Lane, ...],
    lane_id: int,
    s_m: float,
    *,
    route: tuple[int, ...] = (),
    target_lane_id: int | None = None,
    speed_mps: float = 25.0,
    time_s: float = 0.0,
) -> World:
    """The ego alone, ``s_m`` along lane ``lane_id``, driving ``route`` (empty: unknown)."""
    lane = lanes[lane_id]
    start = lane.centerline_m[0]
    nan = np.full(1, np.nan)
    idm = IDMParameters(**{name: nan.copy() for name in IDMParameters.__dataclass_fields__})
    vehicles = VehicleStates(
        id=np.zeros(1, np.int64),
        position_m=np.array([[start[0] + s_m, start[1]]]),
        heading_rad=np.zeros(1),
        speed_mps=np.full(1, speed_mps),
        length_m=np.full(1, 5.0),
        width_m=np.full(1, 2.0),
        lane_id=np.array([lane_id], np.int32),
        lane_longitudinal_m=np.array([s_m]),
        lateral_offset_m=np.zeros(1),
        lane_heading_rad=np.zeros(1),
        target_lane_id=np.array([lane_id if target_lane_id is None else target_lane_id], np.int32),
        target_speed_mps=np.full(1, speed_mps),
        crashed=np.zeros(1, bool),
        on_road=np.ones(1, bool),
        idm=idm,
    )
    return World(time_s=time_s, step=0, vehicles=vehicles, lanes=lanes, routes=(route,) if route else ())


def merge_road(*, through: int = 2, ending: bool = True, after_m: float = 5000.0) -> tuple[Lane, ...]:
    """``a->b`` (100 m) with ``through`` lanes that go on to ``b->c`` (``after_m``), and with ``ending``
    one more on the right that stops at b (an acceleration lane): ids ``0..through`` (the ending lane
    last on a->b), then b->c's."""
    out = [straight(k, "a->b", k, 0.0, 100.0, (through + ending + k,)) for k in range(through)]
    if ending:
        out.append(straight(through, "a->b", through, 0.0, 100.0))
    out += [straight(through + ending + k, "b->c", k, 100.0, after_m) for k in range(through)]
    return tuple(out)
