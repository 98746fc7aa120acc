"""Cheap, conservative lane geometry for the fast engine's broad phases.

Nothing here decides anything by itself: each function only proves that highway-env's own
exact test *would fail* (a lane too far to be the closest, a vehicle too far to be on a
lane), with a slack of :data:`MARGIN_M` far above the rounding error of either computation.
Whatever survives goes through highway-env's own code.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from highway_env.road.lane import AbstractLane, CircularLane, SineLane, StraightLane

MARGIN_M = 1e-6
"""Slack of every broad-phase test [m]. Coordinates here reach 1e4 m, where float64 rounding is
~1e-12 m; 1e-6 m keeps every skip strictly conservative."""


@dataclass(frozen=True, eq=False)
class LaneGeometry:
    """One lane of a network with the bounds its broad phases use.

    Attributes:
        index: highway-env's lane index ``(from, to, id)``.
        lane: the lane itself.
        box: ``(xmin, ymin, xmax, ymax, pad)``: highway-env's ``lane.distance(p)`` is at least the
            max-norm distance from p to the box minus ``pad`` [m]; None for shapes not bounded here.
        near: parameters of :func:`maybe_on` for this lane; None when it cannot tell.
        stock_distance: the lane uses ``AbstractLane``'s own ``distance_with_heading`` (so
            :func:`distance_with_heading` may replay it from known coordinates).
        half_width: ``width / 2`` where the lane's width is one number and its ``on_lane`` is
            ``AbstractLane``'s (so :func:`on_lane` may replay it); None otherwise.
    """

    index: tuple
    lane: AbstractLane
    box: tuple[float, float, float, float, float] | None
    near: tuple | None
    stock_distance: bool
    half_width: float | None

    @classmethod
    def of(cls, index: tuple, lane: AbstractLane) -> LaneGeometry:
        stock = (
            type(lane).distance_with_heading is AbstractLane.distance_with_heading
            and type(lane).distance is AbstractLane.distance
            and type(lane).local_angle is AbstractLane.local_angle
        )
        constant_width = (
            type(lane).on_lane is AbstractLane.on_lane
            and type(lane).width_at in _CONSTANT_WIDTH
            and isinstance(lane.width, (int, float))
        )
        return cls(
            index=index,
            lane=lane,
            box=_box(lane),
            near=_near(lane),
            stock_distance=stock,
            half_width=lane.width / 2 if constant_width else None,
        )


_CONSTANT_WIDTH = (StraightLane.width_at, CircularLane.width_at)
"""``width_at`` methods that return the lane's ``width`` whatever the coordinate."""


def _box(lane: AbstractLane) -> tuple[float, float, float, float, float] | None:
    """Why the box bounds ``distance``: it is |lateral| plus the longitudinal excess beyond the
    lane's ends, the length of a path from p to the centre line (across, then along it), so at
    least the Euclidean distance to the centre line, at least the max-norm distance to its box. A
    sine lane's centre line wanders ``amplitude`` from its straight base line: that is the pad."""
    if type(lane) in (StraightLane, SineLane) and math.isfinite(lane.length):
        pad = abs(float(lane.amplitude)) if type(lane) is SineLane else 0.0
        xs, ys = (float(lane.start[0]), float(lane.end[0])), (float(lane.start[1]), float(lane.end[1]))
        return (min(xs), min(ys), max(xs), max(ys), pad)
    if type(lane) is CircularLane:
        lo, hi = sorted((float(lane.start_phase), float(lane.end_phase)))
        quarter = math.pi / 2
        angles = [lo, hi] + [
            k * quarter for k in range(math.ceil(lo / quarter), math.floor(hi / quarter) + 1)
        ]
        cx, cy, r = float(lane.center[0]), float(lane.center[1]), float(lane.radius)
        xs = [cx + r * math.cos(a) for a in angles]
        ys = [cy + r * math.sin(a) for a in angles]
        return (min(xs), min(ys), max(xs), max(ys), 0.0)
    return None


def box_distance(box: tuple, px: float, py: float) -> float:
    """A lower bound of the Euclidean distance from (px, py) to what ``box`` bounds [m]."""
    xmin, ymin, xmax, ymax, pad = box
    return max(xmin - px, px - xmax, ymin - py, py - ymax) - pad


def box_reach(box: tuple, grow: float, other: tuple) -> float:
    """A lower bound of ``box_distance(other, p)`` [m] for every point p within max-norm distance
    ``grow`` of ``box`` (whose own pad is ignored: add it to ``grow``)."""
    xmin, ymin, xmax, ymax, _ = box
    oxmin, oymin, oxmax, oymax, pad = other
    return (
        max(oxmin - (xmax + grow), (xmin - grow) - oxmax, oymin - (ymax + grow), (ymin - grow) - oymax) - pad
    )


def _near(lane: AbstractLane) -> tuple | None:
    if type(lane) in (StraightLane, SineLane) and math.isfinite(lane.length):
        pad = abs(float(lane.amplitude)) if type(lane) is SineLane else 0.0
        sx, sy = float(lane.start[0]), float(lane.start[1])
        dx, dy = float(lane.direction[0]), float(lane.direction[1])
        lx, ly = float(lane.direction_lateral[0]), float(lane.direction_lateral[1])
        return ("line", sx, sy, dx, dy, lx, ly, float(lane.length), float(lane.width) / 2 + pad)
    if type(lane) is CircularLane:
        return (
            "arc",
            float(lane.center[0]),
            float(lane.center[1]),
            float(lane.radius),
            float(lane.width) / 2,
        )
    return None


def maybe_on(near: tuple, points: list, margin_m: float) -> list[int]:
    """The indexes of ``points`` (x, y pairs) for which highway-env's ``lane.on_lane(p, margin=margin_m)`` may
    hold: a point left out certainly fails it.

    That test is |lateral| <= width / 2 + margin and -VEHICLE_LENGTH <= longitudinal < length +
    VEHICLE_LENGTH. Here the same projections in plain floats, loosened by :data:`MARGIN_M`; a sine
    lane's lateral coordinate differs from its base line's by at most its amplitude. One call per
    lane and decision phase, so the loops are written out.
    """
    if near[0] == "line":
        _, sx, sy, dx, dy, lx, ly, length, half = near
        across = half + margin_m + MARGIN_M
        reach = AbstractLane.VEHICLE_LENGTH + MARGIN_M
        low, high = -reach, length + reach
        return [
            k
            for k, (px, py) in enumerate(points)
            if abs((px - sx) * lx + (py - sy) * ly) <= across
            and low <= (px - sx) * dx + (py - sy) * dy <= high
        ]
    _, cx, cy, radius, half = near
    across = half + margin_m + MARGIN_M
    return [k for k, (px, py) in enumerate(points) if abs(radius - math.hypot(px - cx, py - cy)) <= across]


def on_lane(
    geometry: LaneGeometry | None, lane: AbstractLane, position, s: float, r: float, margin_m: float
) -> bool:
    """``lane.on_lane(position, s, r, margin=margin_m)``: replayed from ``geometry`` without the
    method calls where it knows the lane's half width (the same comparisons of the same values)."""
    half_width = geometry.half_width if geometry is not None else None
    if half_width is None:
        return lane.on_lane(position, s, r, margin=margin_m)
    return abs(r) <= half_width + margin_m and -lane.VEHICLE_LENGTH <= s < lane.length + lane.VEHICLE_LENGTH


def distance_with_heading(lane: AbstractLane, s: float, r: float, heading: float | None) -> float:
    """``AbstractLane.distance_with_heading`` (heading weight 1) from already known coordinates.

    Statement for statement highway-env's, minus the projection it would recompute; only for
    lanes whose :attr:`LaneGeometry.stock_distance` holds. ``abs`` stands for ``np.abs``: the same
    value (the sign bit cleared), as a Python float; the distances are only ever compared.
    """
    if heading is None:
        return abs(r) + max(s - lane.length, 0) + max(0 - s, 0)
    angle = abs(lane.local_angle(heading, s))
    return abs(r) + max(s - lane.length, 0) + max(0 - s, 0) + 1.0 * angle
