"""highway-env's collision handling for pairs that may touch, with its repeated numpy work done once.

:func:`handle_collisions` is ``RoadObject.handle_collisions`` and its ``_is_colliding`` and
``utils.are_polygons_intersecting``, statement for statement, except that values stock
recomputes unchanged are computed once: each object's rectangle and displacement once per
contact phase (nothing moves between two pair tests), and inside the separating-axis test the
relative displacement, the centre difference and the corner projections of the closing vertex
(a repeat of the first). Every numpy operation that remains is stock's, on the same operands.
Only for classes whose collision code and shape are stock (``contacts._stock_shape``).
"""

from __future__ import annotations

import itertools

import numpy as np
from highway_env.utils import interval_distance
from highway_env.vehicle.objects import Obstacle


def handle_collisions(a, b, dt: float, shapes: dict) -> None:
    """``a.handle_collisions(b, dt)``; ``shapes`` keeps rectangles over one contact phase."""
    if b is a or not (a.check_collisions or b.check_collisions):
        return
    if not (a.collidable and b.collidable):
        return
    intersecting, will_intersect, transition = _is_colliding(a, b, dt, shapes)
    if will_intersect and a.solid and b.solid:
        if isinstance(b, Obstacle):
            a.impact = transition
        elif isinstance(a, Obstacle):
            b.impact = transition
        else:
            a.impact = transition / 2
            b.impact = -transition / 2
    if intersecting:
        if a.solid and b.solid:
            a.crashed = True
            b.crashed = True
        if not a.solid:
            a.hit = True
        if not b.solid:
            b.hit = True


def _is_colliding(a, b, dt: float, shapes: dict):
    if np.linalg.norm(b.position - a.position) > (a.diagonal + b.diagonal) / 2 + a.speed * dt:
        return False, False, np.zeros(2)
    return _polygons_intersecting(_shape(a, dt, shapes), _shape(b, dt, shapes))


def _shape(o, dt: float, shapes: dict) -> tuple:
    """``(o.polygon(), its four corners, o.velocity * dt)``, once per object and contact phase."""
    hit = shapes.get(id(o))
    if hit is None:
        polygon = o.polygon()
        hit = shapes[id(o)] = (polygon, list(polygon[:-1]), o.velocity * dt, o)
    return hit


def _polygons_intersecting(shape_a: tuple, shape_b: tuple):
    """``utils.are_polygons_intersecting(a, b, displacement_a, displacement_b)``."""
    a, corners_a, displacement_a, _ = shape_a
    b, corners_b, displacement_b, _ = shape_b
    intersecting = will_intersect = True
    min_distance = np.inf
    translation, translation_axis = None, None
    relative = displacement_a - displacement_b
    centres = None
    for polygon in [a, b]:
        for p1, p2 in itertools.pairwise(polygon):  # stock: zip(polygon, polygon[1:])
            normal = np.array([-p2[1] + p1[1], p2[0] - p1[0]])
            normal /= np.linalg.norm(normal)
            min_a, max_a = _project(corners_a, normal)
            min_b, max_b = _project(corners_b, normal)

            if interval_distance(min_a, max_a, min_b, max_b) > 0:
                intersecting = False

            velocity_projection = normal.dot(relative)
            if velocity_projection < 0:
                min_a += velocity_projection
            else:
                max_a += velocity_projection

            distance = interval_distance(min_a, max_a, min_b, max_b)
            if distance > 0:
                will_intersect = False
            if not intersecting and not will_intersect:
                break
            if abs(distance) < min_distance:
                min_distance = abs(distance)
                if centres is None:
                    centres = a[:-1].mean(axis=0) - b[:-1].mean(axis=0)
                translation_axis = normal if centres.dot(normal) > 0 else -normal

    if will_intersect:
        translation = min_distance * translation_axis
    return intersecting, will_intersect, translation


def _project(corners: list, axis) -> tuple:
    """``utils.project_polygon`` over the distinct corners (the closing vertex repeats the first,
    and a repeat moves neither extreme)."""
    min_p, max_p = None, None
    for p in corners:
        projected = p.dot(axis)
        if min_p is None or projected < min_p:
            min_p = projected
        if max_p is None or projected > max_p:
            max_p = projected
    return min_p, max_p
