"""The fast engine's contact phase: stock ``Road.step``'s pair tests, minus the ones that cannot touch.

Stock tests every vehicle against every later vehicle and every object: a numpy norm first
(``_is_colliding``'s spherical pre-check), then, for the pairs it lets through, highway-env's
separating-axis test on the two rectangles (``utils.are_polygons_intersecting``), about 50
numpy calls. Most pairs the pre-check lets through are vehicles passing in adjacent lanes,
which the rectangle test then finds apart; and "apart" - neither intersecting nor about to -
means ``handle_collisions`` changes nothing at all. Two conservative phases find those pairs
in plain floats: :func:`contact_candidates` (the spherical pre-check, loosened) and
:func:`surely_apart` (the rectangle test, loosened). Every other pair goes through
highway-env's own ``handle_collisions``, in the stock order (impacts overwrite, so order
matters).
"""

from __future__ import annotations

import functools
import math

import numpy as np
from highway_env.vehicle.kinematics import Vehicle
from highway_env.vehicle.objects import RoadObject

from drive_il.sim.fast.collisions import handle_collisions
from drive_il.sim.fast.geometry import MARGIN_M

_SMALL = 12
"""Up to this many objects the contact broad phase loops in Python instead of numpy."""

_ROUNDING = 1e-12
"""Relative slack of :func:`surely_apart` [1/m]: float64 rounding is 1.1e-16, so ten thousand times
the error of any of the few operations either side's projections take."""


def resolve_contacts(vehicles: list, objects: list, dt: float) -> None:
    """Stock ``Road.step``'s contact loop: ``vehicles[i].handle_collisions(other, dt)`` for every
    vehicle and every later vehicle, then every object, in that order; the pairs that provably
    do nothing are skipped, and stock shapes go through :func:`.collisions.handle_collisions`."""
    n = len(vehicles)
    shapes: dict = {}
    for i, j in contact_candidates(vehicles, objects, dt):
        vehicle, other = vehicles[i], (vehicles[j] if j < n else objects[j - n])
        if not (_stock_shape(type(vehicle)) and _stock_shape(type(other))):
            vehicle.handle_collisions(other, dt)
        elif not surely_apart(vehicle, other, dt):
            handle_collisions(vehicle, other, dt, shapes)


def contact_candidates(vehicles: list, objects: list, dt: float) -> list[tuple[int, int]]:
    """The (i, j) pairs stock ``Road.step`` tests, in its order, minus those its pre-check rejects.

    Stock tests vehicle i against vehicles j > i, then against every object (index
    ``len(vehicles) + k`` here). Its ``_is_colliding`` returns "no contact" at once when
    ``|p_j - p_i| > (diag_i + diag_j) / 2 + speed_i dt``; a pair further apart than that plus
    :data:`MARGIN_M` is skipped. Pairs stock would dismiss earlier (not
    collidable) are kept: ``handle_collisions`` still dismisses them itself.
    """
    everything = vehicles + objects
    n, m = len(vehicles), len(everything)
    if n == 0 or m < 2:
        return []
    if m <= _SMALL:  # a few vehicles: plain floats beat numpy's per-call overhead
        return _near_pairs(
            [o.position.tolist() for o in everything],
            [o.diagonal / 2 for o in everything],
            [v.speed * dt + MARGIN_M for v in vehicles],
        )
    position = np.array([o.position for o in everything], np.float64).reshape(m, 2)
    diagonal = np.array([o.diagonal for o in everything], np.float64)
    speed = np.array([o.speed for o in vehicles], np.float64)
    gap = np.hypot(position[None, :, 0] - position[:n, None, 0], position[None, :, 1] - position[:n, None, 1])
    reach = (diagonal[:n, None] + diagonal[None, :]) / 2 + speed[:, None] * dt + MARGIN_M
    later = np.arange(m)[None, :] > np.arange(n)[:, None]  # only j > i, as stock; objects (j >= n) follow
    i, j = np.nonzero((gap <= reach) & later)
    return list(zip(i.tolist(), j.tolist(), strict=True))


def _near_pairs(xy: list, half_diagonal: list[float], slack: list[float]) -> list[tuple[int, int]]:
    """The pairs i < j (i a vehicle) within ``half_diagonal[i] + half_diagonal[j] + slack[i]`` of
    each other, in order: the x gap alone rules out most, then squared distances (both sides of
    the comparison are positive, so squaring keeps it)."""
    out = []
    m = len(xy)
    for i, step in enumerate(slack):
        xi, yi = xy[i]
        own = half_diagonal[i] + step
        for j in range(i + 1, m):
            reach = own + half_diagonal[j]
            xj, yj = xy[j]
            dx = xj - xi
            if dx > reach or -dx > reach:
                continue
            dy = yj - yi
            if dx * dx + dy * dy <= reach * reach:
                out.append((i, j))
    return out


def surely_apart(a, b, dt: float) -> bool:
    """True only if stock ``a._is_colliding(b, dt)`` certainly finds the two neither intersecting
    nor about to (then ``a.handle_collisions(b, dt)`` does nothing).

    Stock's separating-axis test projects both rectangles on each edge normal, stretches a's
    interval by the projection of the relative displacement ``(v_a - v_b) dt``, and finds "will not
    intersect" - and so "does not intersect", the unstretched interval being inside the stretched
    one - as soon as one axis separates the intervals. Here the same projections, from each
    rectangle's centre and half extents instead of its corners, must leave a gap wider than
    the rounding error of either computation (:func:`_slack`). Only for classes whose collision
    code and shape are stock (:func:`_stock_shape`).
    """
    if not (_stock_shape(type(a)) and _stock_shape(type(b))):
        return False
    ax, ay, ac, as_, ahl, ahw = _box(a)
    bx, by, bc, bs, bhl, bhw = _box(b)
    dx = (a.speed * ac - b.speed * bc) * dt
    dy = (a.speed * as_ - b.speed * bs) * dt
    slack = _slack(max(abs(ax), abs(ay), abs(bx), abs(by)) + ahl + bhl, min(ahw, bhw))
    for nx, ny in ((ac, as_), (-as_, ac), (bc, bs), (-bs, bc)):
        centre_a, centre_b = ax * nx + ay * ny, bx * nx + by * ny
        reach_a = ahl * abs(ac * nx + as_ * ny) + ahw * abs(ac * ny - as_ * nx)
        reach_b = bhl * abs(bc * nx + bs * ny) + bhw * abs(bc * ny - bs * nx)
        sweep = dx * nx + dy * ny
        low_a, high_a = centre_a - reach_a + min(sweep, 0.0), centre_a + reach_a + max(sweep, 0.0)
        gap = max(centre_b - reach_b - high_a, low_a - (centre_b + reach_b))
        if gap > slack:
            return True
    return False


def _box(o) -> tuple[float, float, float, float, float, float]:
    """``(x, y, cos heading, sin heading, length / 2, width / 2)`` of a road object, in floats."""
    heading = float(o.heading)
    return (
        float(o.position[0]),
        float(o.position[1]),
        math.cos(heading),
        math.sin(heading),
        float(o.LENGTH) / 2,
        float(o.WIDTH) / 2,
    )


def _slack(scale: float, half_width: float) -> float:
    """How far the gap above may be off stock's [m]: both sides round each projection of points
    ``scale`` from the origin, and stock's edge normals, from corner differences, tilt by about
    the rounding error of a coordinate over the edge's length (times ``scale`` once projected).
    NaN (unknown geometry) makes every gap comparison false, hence no skip."""
    if not (half_width > 0 and math.isfinite(scale)):
        return math.nan
    return MARGIN_M + _ROUNDING * scale * (1 + scale / half_width)


@functools.cache
def _stock_shape(cls: type) -> bool:
    """Whether ``cls`` collides, and has a rectangle and velocity, exactly as ``RoadObject`` does."""
    return (
        cls.handle_collisions is RoadObject.handle_collisions
        and cls._is_colliding is RoadObject._is_colliding
        and cls.polygon is RoadObject.polygon
        and cls.direction is RoadObject.direction
        and cls.velocity in (RoadObject.velocity, Vehicle.velocity)
    )
