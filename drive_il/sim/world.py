"""The privileged ground truth a backend exposes: every vehicle, exactly, and the road.

These types are the only view of the simulator that sensors, experts and
learners get, so that none of them imports highway-env or libsumo. Arrays are
numpy, one row per vehicle, and the types validate their shapes on
construction so that a backend bug surfaces where it is made.

Conventions: positions are in the simulator's world frame [m], headings [rad]
counter-clockwise from the world x axis in that frame, speeds are the signed
speed along the heading [m/s]. Unknown intentions are NaN (floats) or -1 (ids).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

EGO_INDEX = 0
"""Row of the ego vehicle in :class:`VehicleStates`."""


def _check_rows(name: str, array: np.ndarray, n: int, trailing: tuple[int, ...] = ()) -> None:
    expected = (n, *trailing)
    if array.shape != expected:
        raise ValueError(f"{name}: expected shape {expected}, got {array.shape}")


@dataclass(frozen=True, eq=False)
class IDMParameters:
    """Car-following (IDM) and lane-changing (MOBIL) parameters per vehicle, shape ``(N,)`` each.

    IDM: ``a = comfort_accel * (1 - (v / desired_speed)**delta - (gap* / gap)**2)`` with
    ``gap* = min_gap + v * time_headway + v * dv / (2 sqrt(comfort_accel * comfort_decel))``,
    clipped to ``[-max_accel, max_accel]``; highway-env measures ``gap`` centre to centre,
    so its ``min_gap`` includes a vehicle length. MOBIL: change lane when the own gain plus
    ``politeness`` times the followers' gain exceeds ``lane_change_min_gain`` and the new
    follower brakes no harder than ``lane_change_max_braking``.

    NaN where the simulator does not model the vehicle with IDM/MOBIL (the ego
    driven by a policy, for example).
    """

    desired_speed_mps: np.ndarray
    comfort_accel_mps2: np.ndarray
    time_headway_s: np.ndarray
    min_gap_m: np.ndarray
    max_accel_mps2: np.ndarray
    comfort_decel_mps2: np.ndarray
    delta: np.ndarray
    politeness: np.ndarray
    lane_change_min_gain_mps2: np.ndarray
    lane_change_max_braking_mps2: np.ndarray

    def __post_init__(self) -> None:
        n = self.desired_speed_mps.shape[0]
        for f in fields(self):
            _check_rows(f"idm.{f.name}", getattr(self, f.name), n)

    def take(self, rows: np.ndarray) -> IDMParameters:
        """The parameters of the vehicles at ``rows`` (an index array), in that order."""
        return IDMParameters(**{f.name: getattr(self, f.name)[rows] for f in fields(self)})

    def extended(self, more: IDMParameters) -> IDMParameters:
        """These vehicles' parameters, then ``more``'s."""
        return IDMParameters(
            **{f.name: np.concatenate([getattr(self, f.name), getattr(more, f.name)]) for f in fields(self)}
        )


@dataclass(frozen=True, eq=False)
class VehicleStates:
    """State of N vehicles; row :data:`EGO_INDEX` (0) is the ego.

    Attributes:
        id: ``(N,)`` int64, stable for a vehicle over an episode.
        position_m: ``(N, 2)`` float64, centre of the vehicle in the world frame [m].
        heading_rad: ``(N,)`` float64 [rad].
        speed_mps: ``(N,)`` float64, signed speed along the heading [m/s].
        length_m, width_m: ``(N,)`` float64 [m].
        lane_id: ``(N,)`` int32, index into :attr:`World.lanes` of the lane the vehicle is on.
        lane_longitudinal_m: ``(N,)`` float64, arc length along that lane [m].
        lateral_offset_m: ``(N,)`` float64, signed offset from the lane centre line [m],
            positive towards the lane's right in highway-env's convention (y grows to the right).
        lane_heading_rad: ``(N,)`` float64, heading of the lane at the vehicle [rad].
        target_lane_id: ``(N,)`` int32, lane the vehicle is steering to, -1 if unknown.
        target_speed_mps: ``(N,)`` float64, speed the vehicle's controller tracks [m/s], NaN if unknown.
        crashed: ``(N,)`` bool.
        on_road: ``(N,)`` bool.
        idm: per-vehicle IDM/MOBIL parameters.
    """

    id: np.ndarray
    position_m: np.ndarray
    heading_rad: np.ndarray
    speed_mps: np.ndarray
    length_m: np.ndarray
    width_m: np.ndarray
    lane_id: np.ndarray
    lane_longitudinal_m: np.ndarray
    lateral_offset_m: np.ndarray
    lane_heading_rad: np.ndarray
    target_lane_id: np.ndarray
    target_speed_mps: np.ndarray
    crashed: np.ndarray
    on_road: np.ndarray
    idm: IDMParameters

    def __post_init__(self) -> None:
        n = self.id.shape[0]
        if n < 1:
            raise ValueError("VehicleStates needs at least the ego vehicle")
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, np.ndarray):
                _check_rows(f.name, value, n, (2,) if f.name == "position_m" else ())
        if self.idm.desired_speed_mps.shape[0] != n:
            raise ValueError("idm: row count differs from the vehicles'")

    def __len__(self) -> int:
        return int(self.id.shape[0])

    def take(self, rows: np.ndarray) -> VehicleStates:
        """The vehicles at ``rows`` (an index array), in that order; the ego only if ``rows`` starts with 0."""
        return VehicleStates(
            **{
                f.name: getattr(self, f.name).take(rows) if f.name == "idm" else getattr(self, f.name)[rows]
                for f in fields(self)
            }
        )

    def extended(self, more: VehicleStates) -> VehicleStates:
        """These vehicles, then ``more``'s, in that order."""
        return VehicleStates(
            **{
                f.name: self.idm.extended(more.idm)
                if f.name == "idm"
                else np.concatenate([getattr(self, f.name), getattr(more, f.name)])
                for f in fields(self)
            }
        )

    @property
    def velocity_mps(self) -> np.ndarray:
        """``(N, 2)`` world-frame velocity [m/s]."""
        return self.speed_mps[:, None] * np.stack(
            [np.cos(self.heading_rad), np.sin(self.heading_rad)], axis=1
        )

    def arrays(self) -> dict[str, np.ndarray]:
        """Every array by dotted name (``idm.delta``), for comparison and logging."""
        out: dict[str, np.ndarray] = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, IDMParameters):
                out.update({f"idm.{g.name}": getattr(value, g.name) for g in fields(value)})
            else:
                out[f.name] = value
        return out


@dataclass(frozen=True, eq=False)
class Lane:
    """One lane of the road network.

    Attributes:
        id: index of the lane in :attr:`World.lanes`.
        key: the simulator's own name for it (``"a->b:1"`` in highway-env).
        segment: name of the road segment (lanes side by side share it).
        index_in_segment: lateral position within the segment (0 = leftmost in highway-env).
        centerline_m: ``(M, 2)`` float64 points along the centre line [m], M >= 2.
        width_m: lane width [m].
        speed_limit_mps: legal speed [m/s], NaN when the simulator sets none.
        length_m: arc length [m] (``inf`` for an unbounded lane).
        successor_ids: lanes that continue this one where it ends (start within 1 m of its end);
            empty when the lane ends, as a merge lane does.
        priority: right of way where lanes meet or cross: a vehicle on a lane of lower priority
            yields to one on a lane of higher priority (highway-env's ``lane.priority``, SUMO's
            edge priority); equal priorities follow the simulator's own rule (0 when it has none).
    """

    id: int
    key: str
    segment: str
    index_in_segment: int
    centerline_m: np.ndarray
    width_m: float
    speed_limit_mps: float
    length_m: float
    successor_ids: tuple[int, ...] = ()
    priority: int = 0

    def __post_init__(self) -> None:
        if self.centerline_m.ndim != 2 or self.centerline_m.shape[1] != 2 or self.centerline_m.shape[0] < 2:
            raise ValueError(
                f"lane {self.key}: centerline_m must be (M>=2, 2), got {self.centerline_m.shape}"
            )


@dataclass(frozen=True, eq=False)
class World:
    """A snapshot of the privileged ground truth at one decision step.

    Attributes:
        time_s: simulation time since reset [s].
        step: decision steps since reset.
        vehicles: every vehicle, ego first.
        lanes: the road network's lanes; static over an episode.
        routes: per vehicle, in row order, the lane ids it plans to drive, each the lane the
            simulator switches it to when the one before ends (usually a successor; a roundabout's
            entry lane joins the ring part-way along): first the lane it steers to (its own unless it
            is changing lanes), as far as the simulator knows its route; an empty tuple for a
            vehicle whose route is unknown, and ``()`` when no vehicle's route is known. Privileged:
            sensors never read it.
    """

    time_s: float
    step: int
    vehicles: VehicleStates
    lanes: tuple[Lane, ...]
    routes: tuple[tuple[int, ...], ...] = ()

    def __post_init__(self) -> None:
        if not self.routes:
            return
        if len(self.routes) != len(self.vehicles):
            raise ValueError(
                f"routes: expected one per vehicle ({len(self.vehicles)}), got {len(self.routes)}"
            )
        n = len(self.lanes)
        for row, route in enumerate(self.routes):
            if any(not 0 <= lane < n for lane in route):
                raise ValueError(f"routes[{row}]: lane ids must index lanes (0..{n - 1}), got {route}")

    def route_of(self, row: int) -> tuple[int, ...]:
        """The lane ids vehicle ``row`` plans to drive (empty when unknown)."""
        return self.routes[row] if self.routes else ()

    @property
    def ego(self) -> int:
        return EGO_INDEX

    def same_as(self, other: World) -> tuple[bool, str]:
        """Bit-exact comparison; returns ``(equal, first differing field)``."""
        if self.time_s != other.time_s:
            return False, "time_s"
        if self.step != other.step:
            return False, "step"
        mine, theirs = self.vehicles.arrays(), other.vehicles.arrays()
        for name, value in mine.items():
            if value.shape != theirs[name].shape:
                return False, f"vehicles.{name} (shape)"
            if not np.array_equal(value, theirs[name], equal_nan=value.dtype.kind == "f"):
                return False, f"vehicles.{name}"
        if self.routes != other.routes:
            return False, "routes"
        return True, ""
