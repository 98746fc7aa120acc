"""highway-env's IDM/MOBIL and controlled vehicles with their per-step hot paths made cheap.

Each method here is highway-env 1.12.1's own, statement for statement, with two kinds of
change that cannot alter a single bit of the result:

* ``np.clip`` on a scalar goes through three Python wrappers (``fromnumeric`` ->
  ``_wrapit`` -> ``_methods._clip``) before it reaches the ``clip`` ufunc, a microsecond in all;
  :func:`_clip` answers the cases whose result every numpy version agrees on with two
  comparisons, and hands the others (ties, NaN) to that ufunc.
* Arithmetic that numpy does elementwise on a two-vector (``Vehicle.step``'s move) is done on
  its two floats: IEEE addition and multiplication round the same in both.
* A lane projection of a vehicle inside the decision phase comes from the road's cache
  (:meth:`FastRoad.lane_coordinates <drive_il.sim.fast_highway.FastRoad.lane_coordinates>`),
  the value highway-env's ``lane.local_coordinates`` returned for the same lane and position.

Transcendentals, ``np.power`` and dot products stay numpy calls: their results can differ
from ``math``'s in the last bit (SIMD kernels, fused multiply-adds), and bit-identical
trajectories are the contract. Copy a stock method here only with a test that diffs it.
"""

from __future__ import annotations

import functools

import numpy as np
from highway_env import utils
from highway_env.vehicle.behavior import IDMVehicle
from highway_env.vehicle.controller import MDPVehicle
from highway_env.vehicle.kinematics import Vehicle

from drive_il.sim.fast.network import FastRoadNetwork
from drive_il.sim.fast.road import FastRoad, lane_coordinates

try:  # numpy >= 2 moved its internals to numpy._core; pyproject admits numpy 1.26 too
    from numpy._core.umath import clip as _clip_ufunc
except ImportError:  # pragma: no cover
    from numpy.core.umath import clip as _clip_ufunc
"""The ufunc behind ``np.clip``: same values and dtype, without its wrappers."""


def _clip(x, low, high):
    """``np.clip(x, low, high)`` of a scalar: the same value (a Python number where it is a bound).

    Strictly inside the bounds it is ``x``, strictly beyond one it is that bound, whatever
    numpy's tie rules (which changed between versions: which of two equal zeros survives);
    ties, NaN and bounds out of order go to numpy's own ufunc.
    """
    if low < high:
        if low < x < high:
            return x
        if x > high:
            return high
        if x < low:
            return low
    return _clip_ufunc(x, low, high)


def _steering_control(self, target_lane_index) -> float:
    """``ControlledVehicle.steering_control``, with the cached projection and the bare clip."""
    target_lane = self.road.network.get_lane(target_lane_index)
    lane_coords = lane_coordinates(self.road, target_lane, self)
    lane_next_coords = lane_coords[0] + self.speed * self.TAU_PURSUIT
    lane_future_heading = target_lane.heading_at(lane_next_coords)
    lateral_speed_command = -self.KP_LATERAL * lane_coords[1]
    heading_command = np.arcsin(_clip(lateral_speed_command / utils.not_zero(self.speed), -1, 1))
    heading_ref = lane_future_heading + _clip(heading_command, -np.pi / 4, np.pi / 4)
    heading_rate_command = self.KP_HEADING * utils.wrap_to_pi(heading_ref - self.heading)
    slip_angle = np.arcsin(_clip(self.LENGTH / 2 / utils.not_zero(self.speed) * heading_rate_command, -1, 1))
    steering_angle = np.arctan(2 * np.tan(slip_angle))
    steering_angle = _clip(steering_angle, -self.MAX_STEERING_ANGLE, self.MAX_STEERING_ANGLE)
    return float(steering_angle)


def _step(self, dt: float) -> None:
    """``Vehicle.step``, the move added to the position's two floats in place (stock builds the
    velocity as an array, scales it and adds it: the same products and sums, elementwise)."""
    self.clip_actions()
    delta_f = self.action["steering"]
    beta = np.arctan(1 / 2 * np.tan(delta_f))
    speed, position = self.speed, self.position
    position[0] += speed * np.cos(self.heading + beta) * dt
    position[1] += speed * np.sin(self.heading + beta) * dt
    if self.impact is not None:
        self.position += self.impact
        self.crashed = True
        self.impact = None
    self.heading += self.speed * np.sin(beta) / (self.LENGTH / 2) * dt
    self.speed += self.action["acceleration"] * dt
    self.on_state_update()


def _on_state_update(self) -> None:
    """``Vehicle.on_state_update``: the closest-lane search starts from the lane it was on, and the
    projections it computes after this move are kept for the decision phase."""
    if self.road:
        road, network = self.road, self.road.network
        found = None
        if isinstance(road, FastRoad) and isinstance(network, FastRoadNetwork):
            found = network.closest(self.position, self.heading, self.lane_index, road, self)
        if found is None:
            self.lane_index = network.get_closest_lane_index(self.position, self.heading)
            self.lane = network.get_lane(self.lane_index)
        else:  # the lane found is get_lane's answer for its index
            self.lane_index, self.lane = found.index, found.lane
        if self.road.record_history:
            self.history.appendleft(self.create_from(self))


def _follow_road(self) -> None:
    """``ControlledVehicle.follow_road``, with the cached projection (``after_end`` takes it as given)."""
    lane = self.road.network.get_lane(self.target_lane_index)
    if lane.after_end(self.position, *lane_coordinates(self.road, lane, self)):
        self.target_lane_index = self.road.network.next_lane(
            self.target_lane_index,
            route=self.route,
            position=self.position,
            np_random=self.road.np_random,
        )


class FastMDPVehicle(MDPVehicle):
    """The ego of discrete meta-actions.

    The shared methods are assigned, not mixed in: CPython refuses ``__class__`` assignment to a
    class with an extra base, even a slot-less one."""

    steering_control = _steering_control
    step = _step
    on_state_update = _on_state_update
    follow_road = _follow_road

    def act(self, action=None) -> None:
        """``MDPVehicle.act``; with no action (the road's call at every simulation step) that is
        ``ControlledVehicle.act(None)``, written out with the bare clip."""
        if action is not None:
            MDPVehicle.act(self, action)
            return
        self.follow_road()
        action = {
            "steering": self.steering_control(self.target_lane_index),
            "acceleration": self.speed_control(self.target_speed),
        }
        action["steering"] = _clip(action["steering"], -self.MAX_STEERING_ANGLE, self.MAX_STEERING_ANGLE)
        Vehicle.act(self, action)


class FastIDMVehicle(IDMVehicle):
    """highway-env's IDM (longitudinal) and MOBIL (lateral) traffic vehicle."""

    steering_control = _steering_control
    on_state_update = _on_state_update
    follow_road = _follow_road

    def act(self, action=None):
        if self.crashed:
            return
        action = {}
        self.follow_road()
        if self.enable_lane_change:
            self.change_lane_policy()
        action["steering"] = self.steering_control(self.target_lane_index)
        action["steering"] = _clip(action["steering"], -self.MAX_STEERING_ANGLE, self.MAX_STEERING_ANGLE)
        front_vehicle, rear_vehicle = self.road.neighbour_vehicles(self, self.lane_index)
        action["acceleration"] = self.acceleration(
            ego_vehicle=self, front_vehicle=front_vehicle, rear_vehicle=rear_vehicle
        )
        if self.lane_index != self.target_lane_index:
            front_vehicle, rear_vehicle = self.road.neighbour_vehicles(self, self.target_lane_index)
            target_idm_acceleration = self.acceleration(
                ego_vehicle=self, front_vehicle=front_vehicle, rear_vehicle=rear_vehicle
            )
            action["acceleration"] = min(action["acceleration"], target_idm_acceleration)
        action["acceleration"] = _clip(action["acceleration"], -self.ACC_MAX, self.ACC_MAX)
        Vehicle.act(self, action)

    def step(self, dt: float) -> None:
        self.timer += dt
        _step(self, dt)

    def acceleration(self, ego_vehicle, front_vehicle=None, rear_vehicle=None) -> float:
        if not ego_vehicle or not _is_vehicle(type(ego_vehicle)):
            return 0
        ego_target_speed = getattr(ego_vehicle, "target_speed", 0)  # stock: any Vehicle may ask
        lane = ego_vehicle.lane
        if lane and lane.speed_limit is not None:
            ego_target_speed = _clip(ego_target_speed, 0, lane.speed_limit)
        acceleration = self.COMFORT_ACC_MAX * (
            1 - np.power(max(ego_vehicle.speed, 0) / abs(utils.not_zero(ego_target_speed)), self.DELTA)
        )
        if front_vehicle:
            road = self.road
            d = lane_coordinates(road, lane, front_vehicle)[0] - lane_coordinates(road, lane, ego_vehicle)[0]
            acceleration -= self.COMFORT_ACC_MAX * np.power(
                self.desired_gap(ego_vehicle, front_vehicle) / utils.not_zero(d), 2
            )
        return acceleration

    def desired_gap(self, ego_vehicle, front_vehicle=None, projected: bool = True) -> float:
        d0 = self.DISTANCE_WANTED
        tau = self.TIME_WANTED
        if projected:
            ego_direction, ego_velocity = _kinematics(self.road, ego_vehicle)
            dv = np.dot(ego_velocity - _kinematics(self.road, front_vehicle)[1], ego_direction)
        else:
            dv = ego_vehicle.speed - front_vehicle.speed
        d_star = (
            d0
            + ego_vehicle.speed * tau
            + ego_vehicle.speed * dv / _two_sqrt_ab(self.COMFORT_ACC_MAX, self.COMFORT_ACC_MIN)
        )
        return d_star


@functools.cache
def _two_sqrt_ab(comfort_acc_max: float, comfort_acc_min: float) -> float:
    """``2 * np.sqrt(ab)`` of stock ``desired_gap``: a function of two class constants, computed once."""
    ab = -comfort_acc_max * comfort_acc_min
    return 2 * np.sqrt(ab)


@functools.cache
def _is_vehicle(cls: type) -> bool:
    """``isinstance(v, Vehicle)`` by class, once per class (an ABC's check is a slow path)."""
    return issubclass(cls, Vehicle)


def _kinematics(road, obj) -> tuple[np.ndarray, np.ndarray]:
    """``(obj.direction, obj.velocity)``, once per decision phase on the fast road (see
    :meth:`FastRoad.kinematics_of`) for the classes whose velocity is ``speed * direction``."""
    if type(obj) in _SPEED_TIMES_DIRECTION and isinstance(road, FastRoad):
        return road.kinematics_of(obj)
    return obj.direction, obj.velocity


FAST_VEHICLE_CLASSES: dict[type, type] = {IDMVehicle: FastIDMVehicle, MDPVehicle: FastMDPVehicle}
"""Stock class -> fast twin. Only these exact classes are swapped: a subclass (LinearVehicle,
say) may override what the twin re-implements, so it stays stock."""

_SPEED_TIMES_DIRECTION = frozenset({FastIDMVehicle, FastMDPVehicle, IDMVehicle, MDPVehicle})
