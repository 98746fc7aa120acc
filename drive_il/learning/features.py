"""Fixed feature maps a student applies to its own sensor output before the network.

Measured on the default scenario (same 6,114 labels, 20 evaluation episodes): the raw
object list gave 90% collisions, raw plus lane slots 40%, lane slots alone 30%. Gaps are
bumper to bumper with a proximity term, so that a car *alongside* (centres 2 m apart, falling
back, time-to-collision infinite) reads as close: most crashes were lane changes into such a
car (on 3,600 labels this alone did not change BC's collision rate measurably: 36% -> 38%
over 50 episodes). :func:`hold` adds a one-frame memory against missed detections; :func:`track` a
tracker's, which moves each car it remembers and tells a car seen again from a new one.

They use nothing but the sensor's array (the student still sees only its sensor); they
re-express it in a form a small network learns from few labels. The ``kinematics``
sensor lists the K nearest vehicles in order of distance, so "the car ahead in my lane"
sits in a different row every step; :func:`lane_slots` gathers, for the ego's lane and the
lanes beside it, the nearest vehicle ahead and behind, their gaps and closing speeds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drive_il.config import FeatureMap
from drive_il.errors import PolicyError
from drive_il.sensors.spec import FeatureSpec

LANE_WIDTH_M = 4.0
BANDS = (-1, 0, 1)
"""Lateral bands relative to the ego: the lane on the ego's -y side, its own, the +y side."""
NO_GAP_M = 100.0
"""Gap reported when no vehicle is seen in a slot [m]."""
CAR_LENGTH_M = 5.0
"""Centre distance at which two cars in one lane touch; the sensor reports centres only."""
SLOT_FEATURES = ("gap_m", "closing_mps", "inverse_ttc_per_s", "proximity_per_m", "overlap")
PER_SLOT = len(SLOT_FEATURES)


EGO_FEATURES = 5
SLOTS = len(BANDS) * 2


@dataclass(frozen=True)
class SlotLayout:
    """Which lanes a lane-slot feature map covers and what it reads per slot.

    Slot ``k`` is band ``k // 2 - half_bands``, the nearest car ahead when ``k`` is even, behind when
    odd; each slot holds :data:`SLOT_FEATURES`, then ``approach_mps`` with ``lateral``.
    """

    half_bands: int
    """Lanes covered on each side of the ego's own: 1 gives bands -1, 0, +1."""
    lateral: bool
    """Per slot also the car's lateral speed towards the ego [m/s] (positive: closing sideways)."""
    memory: int
    """Frames held over (:func:`hold`): 0 none, 1 the last frame, 2 the last two."""
    aligned: bool = False
    """A remembered frame's cars are re-banded by the ego's lane change since (:func:`lane_shift`)."""
    tracked: bool = False
    """The slots read the tracks of :func:`track` over the remembered frames, not the :func:`hold` of them."""

    @property
    def held(self) -> bool:
        return self.memory > 0

    @property
    def bands(self) -> tuple[int, ...]:
        return tuple(range(-self.half_bands, self.half_bands + 1))

    @property
    def slots(self) -> int:
        return 2 * len(self.bands)

    @property
    def per_slot(self) -> int:
        return PER_SLOT + int(self.lateral)

    @property
    def inputs(self) -> int:
        """Width of the feature vector: the ego's row, then every slot."""
        return EGO_FEATURES + self.per_slot * self.slots


NARROW = SlotLayout(half_bands=1, lateral=False, memory=0)
"""The lane slots of :data:`FeatureMap.LANE_SLOTS`: the ego's lane and one lane each side."""
WIDE = SlotLayout(half_bands=2, lateral=True, memory=1)
"""The slots of :data:`FeatureMap.HELD_WIDE_SLOTS`."""
LAYOUTS = {
    FeatureMap.LANE_SLOTS: NARROW,
    FeatureMap.HELD_LANE_SLOTS: SlotLayout(half_bands=1, lateral=False, memory=1),
    FeatureMap.HELD2_LANE_SLOTS: SlotLayout(half_bands=1, lateral=False, memory=2),
    FeatureMap.ALIGNED_LANE_SLOTS: SlotLayout(half_bands=1, lateral=False, memory=1, aligned=True),
    FeatureMap.HELD_WIDE_SLOTS: WIDE,
    FeatureMap.TRACKED_LANE_SLOTS: SlotLayout(half_bands=1, lateral=False, memory=1, tracked=True),
}
"""The lane-slot layout of each feature map that has one (the raw map has none)."""


def slot_values(gap_centre_m: np.ndarray, closing_mps: np.ndarray, found: np.ndarray) -> list[np.ndarray]:
    """The :data:`SLOT_FEATURES` of one slot from the centre distance and closing speed.

    ``gap_m`` is bumper to bumper, centre distance less :data:`CAR_LENGTH_M`, and negative
    (down to -5 m) while the two cars overlap lengthwise: a car right beside the ego and one
    that has just fallen behind it both touch it, but only the first is hit by a lane change
    (floored at 0, the two read the same, and cutting in on a car alongside while passing it
    was the commonest crash of a DAgger student on the default scenario, 6 of 11 on 100
    validation episodes). The inverse time-to-collision is ``max(closing, 0) / max(gap, 0.5)``
    and the proximity ``1 / (1 + max(gap, 0))`` is large for a car alongside whether or not it
    is closing in. ``overlap`` is the share of a car length the two overlap, ``clip(-gap / L, 0, 1)``,
    on a scale the normalisation does not flatten (the gap barely moves once normalised beside the
    100 m of empty slots). Measured, it made no difference beyond noise: 7.5% collisions with it,
    5.0% without, over 200 validation episodes on the same labels. Empty slots read ``NO_GAP_M``
    and zeros.
    """
    gap = np.where(found, gap_centre_m - CAR_LENGTH_M, NO_GAP_M)
    closing = np.where(found, closing_mps, 0.0)
    return [
        gap,
        closing,
        np.maximum(closing, 0.0) / np.maximum(gap, 0.5),
        np.where(found, 1.0 / (1.0 + np.maximum(gap, 0.0)), 0.0),
        np.where(found, np.clip(-gap / CAR_LENGTH_M, 0.0, 1.0), 0.0),
    ]


def lane_shift(current: np.ndarray, earlier: np.ndarray) -> np.ndarray:
    """``(B,)`` lanes the ego moved towards +y between two ``(B, 1+K, 5)`` kinematics frames, float32.

    Read from the ego row's ``lanes_left`` (column 0): one more lane on its left is one lane moved to
    its right (+y). A car in band ``b`` of the earlier frame is in band ``b - shift`` of the later one,
    if it kept its lane. Without this, the frame before a lane change describes the lanes the ego has
    left: in 3 of the default student's 10 crashes on validation seeds 200000-200299 it changed lanes
    twice in a row into a car its held slots had filed under the wrong lane. Where the road's lane count
    changed between the frames (``lanes_left + lanes_right``, column 4: a merge, a lane ending, an
    off-road fallback), a change in ``lanes_left`` need not be the ego moving, and the shift is 0.
    """
    now, then = np.asarray(current, np.float32)[:, 0], np.asarray(earlier, np.float32)[:, 0]
    same_road = now[:, 0] + now[:, 4] == then[:, 0] + then[:, 4]
    return np.where(same_road, now[:, 0] - then[:, 0], 0.0).astype(np.float32)


def lane_slots(
    observations: np.ndarray, layout: SlotLayout = NARROW, shift: np.ndarray | None = None
) -> np.ndarray:
    """``(B, 1+K, 5)`` kinematics observations to ``(B, layout.inputs)`` slot features, float32.

    Per band, for the nearest vehicle ahead and the nearest behind (by centre distance): the
    :func:`slot_values` of its gap and closing speed (positive when the gap shrinks); with
    ``layout.lateral``, then its lateral speed towards the ego, ``-sign(dy) * dvy`` (0 in an empty slot).
    ``shift``: ``(B,)`` whole lanes subtracted from every car's band (:func:`lane_shift`), to read an
    earlier frame in the lanes of a later one; 0 when not given.
    """
    obs = np.asarray(observations, np.float32)
    ego = obs[:, 0, :]
    others = obs[:, 1:, :]
    present = others[..., 0] > 0.5
    dx, dy, dvx, dvy = others[..., 1], others[..., 2], others[..., 3], others[..., 4]
    band = np.rint(dy / LANE_WIDTH_M)
    if shift is not None:
        band = band - np.asarray(shift, np.float32)[:, None]
    rows = np.arange(len(obs))
    out = [ego]
    for b in layout.bands:
        in_band = present & (band == b)
        for ahead in (True, False):
            mask = in_band & ((dx > 0) if ahead else (dx <= 0))
            distance = np.where(mask, np.abs(dx), np.inf)
            k = distance.argmin(axis=1)
            found = np.isfinite(distance[rows, k])
            rel = dvx[rows, k]
            values = slot_values(np.where(found, distance[rows, k], 0.0), -rel if ahead else rel, found)
            if layout.lateral:
                approach = -np.sign(dy[rows, k].astype(np.float64)) * dvy[rows, k]
                values.append(np.where(found, approach, 0.0))
            out += [v[:, None] for v in values]
    return np.concatenate(out, axis=1).astype(np.float32)


def hold(current: np.ndarray, *earlier: np.ndarray, layout: SlotLayout = NARROW) -> np.ndarray:
    """Per slot, the reading of whichever frame saw the closest car: ``(B, F)`` slot features each.

    ``earlier``: the slot features of earlier frames, most recent first (ties keep the more recent).
    The sensor misses each car in 5% of its frames (``dropout``), and a frame without the car
    alongside reads as a free lane: without a memory, that was about 40% of a BC student's
    crashes on the default scenario (38% of episodes with dropout, 22% with the same student
    and no dropout). A tracker coasts a track through missed detections; this does the same,
    conservatively (a car that really left a slot is kept as many frames longer). One frame is
    not always enough: of the default student's 10 crashes on validation seeds 200000-200299, in 2
    the car it changed lanes into had been missed in both the current and the last frame. Two frames
    (``held2_lane_slots``) did not drive better (README, status).
    """
    out = np.array(current, np.float32, copy=True)
    for frame in earlier:
        prev = np.asarray(frame, np.float32)
        for slot in range(layout.slots):
            cols = slice(EGO_FEATURES + layout.per_slot * slot, EGO_FEATURES + layout.per_slot * (slot + 1))
            closer = prev[:, cols.start] < out[:, cols.start]
            out[closer, cols] = prev[closer, cols]
    return out


TRACK_PERIOD_S = 1.0
"""The time between two frames a tracker predicts over [s]: one decision at ``decision_hz: 1``."""
GATE_DX_M = 6.0
"""Longitudinal half-axis of the gate within which a detection continues a track [m]."""
GATE_DY_M = 3.0
"""Lateral half-axis of the gate [m]. On the default run's 15,560 training steps, 89.1% of detections had a
predicted track of the frame before within a gate of (6, 3) m, 85.2% within (6, 2); two tracks were within
it for 0.8% of detections (0.1%), and then the nearer one takes it."""


def _ego_lateral(frame: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per sample of ``(B, 1+K, 5)`` frames: the ego's lateral position across the road ``4 * lanes_left +
    lateral_offset_m`` [m], its lateral speed ``speed * heading_error`` [m/s] (small angles), its road's
    lane count."""
    ego = frame[:, 0]
    return LANE_WIDTH_M * ego[:, 0] + ego[:, 2], ego[:, 1] * ego[:, 3], ego[:, 0] + ego[:, 4]


def track(frames: list[np.ndarray]) -> np.ndarray:
    """The tracked object list at the last of ``frames``, ``(B, 1 + K * len(frames), 5)`` float32.

    ``frames``: ``(B, 1+K, 5)`` kinematics frames of one episode, oldest first. Rows are the ego's row of
    the last frame, then a track per row (``presence`` 1) and empty rows (all zeros). Why: the sensor misses
    each car in 5% of its frames, and measured at the main job's budget (six networks each, validation
    seeds 200300-200599) missed detections cost the default student more than noise does (59/1,800
    collisions without dropout, 60/1,800 without noise, 68/1,800 with both). :func:`hold` keeps, per slot,
    the closest reading of the last frames, unmoved; a tracker keeps each car and moves it.

    How, frame by frame after the first (whose detections start the tracks), over ``dt`` =
    :data:`TRACK_PERIOD_S`, or 0 where a frame equals the one before (NaN where both have NaN): an episode's
    first frames repeat its first observation, and a delayed sensor repeats its first measurement (a
    noise-free sensor that reads exactly the same twice holds its coasted tracks still for that second):

    * A track and a detection are compared at the track's position moved by the mean of their two
      relative velocities over ``dt`` (exact under constant relative acceleration; the ego's own speed
      changes make the relative one change). Where the ego changed lanes between the frames (``lanes_left``
      changed, the road's lane count did not), its lateral motion is taken as measured, ``4 * lanes_left
      + lateral_offset_m``, in place of what the two velocities integrate: a lane change at 1 Hz starts and
      ends between two frames, and on the default run's data only 20% of detections after one were within
      the gate without this, 70% with it.
    * Detections continue tracks greedily, the pair with the smallest ``(ex / GATE_DX_M)**2 + (ey /
      GATE_DY_M)**2`` first, within the gate (``<= 1``); ties go to the lower track, then detection,
      index. A continued track takes its detection's measurement as it is (no smoothing: noise alone cost
      little); a track without a detection coasts, at the mean of its last relative velocity and the one the
      ego's own speed change since makes of it (``dvx - (speed_now - speed_then)``, the other car's speed
      taken as kept), which it keeps; a detection without a track starts one in the first free row. Why the
      ego's speed: in a crash on validation seed 200090 the ego sped up by 4 m/s between two frames and its
      coasted car, 2.7 m off, fell out of the slots; retrained on the default run's aggregate (network seeds
      0-5, validation seeds 200300-200599) the tracked slots crashed in 23/1,800 with it, 40/1,800 without
      (15 vs 32 discordant pairs, exact McNemar p = 0.019).
    * A track lives as long as the window: it coasts over at most ``len(frames) - 1`` missed frames.

    Predicting, not holding, is the difference from a naive coast: a car detected again is its detection,
    not a second car beside it (moving the held frame before the hold did that, and was worse: 107/1,800
    against 68/1,800, README).
    """
    first = np.asarray(frames[0], np.float64)
    b, rows = first.shape[0], first.shape[1] - 1
    capacity = rows * len(frames)
    pos, vel = np.zeros((b, capacity, 2)), np.zeros((b, capacity, 2))
    alive = np.zeros((b, capacity), bool)
    alive[:, :rows] = first[:, 1:, 0] > 0.5
    pos[:, :rows], vel[:, :rows] = first[:, 1:, 1:3], first[:, 1:, 3:5]
    samples = np.arange(b)
    previous = first
    for frame in frames[1:]:
        frame = np.asarray(frame, np.float64)
        differs = (frame != previous) & ~(np.isnan(frame) & np.isnan(previous))  # NaN in both: the same
        dt = np.where(np.any(differs, axis=(1, 2)), TRACK_PERIOD_S, 0.0)
        (y_then, vy_then, lanes_then), (y_now, vy_now, lanes_now) = (
            _ego_lateral(previous),
            _ego_lateral(frame),
        )
        changed = (lanes_now == lanes_then) & (frame[:, 0, 0] != previous[:, 0, 0])
        lateral = np.where(changed, dt * (0.5 * (vy_then + vy_now)) - (y_now - y_then), 0.0)
        seen = frame[:, 1:, 0] > 0.5
        det_pos, det_vel = frame[:, 1:, 1:3], frame[:, 1:, 3:5]
        mean_vel = 0.5 * (vel[:, :, None, :] + det_vel[:, None, :, :])
        ex = (pos[:, :, None, 0] + dt[:, None, None] * mean_vel[..., 0] - det_pos[:, None, :, 0]) / GATE_DX_M
        ey = (pos[:, :, None, 1] + dt[:, None, None] * mean_vel[..., 1] + lateral[:, None, None]
              - det_pos[:, None, :, 1]) / GATE_DY_M  # fmt: skip
        cost = ex * ex + ey * ey
        cost = np.where(alive[:, :, None] & seen[:, None, :] & (cost <= 1.0), cost, np.inf)
        speed_change = np.where(dt > 0, frame[:, 0, 1] - previous[:, 0, 1], 0.0)  # the ego's [m/s]
        coast_vel = vel.copy()
        coast_vel[..., 0] -= speed_change[:, None]
        pos = np.where(alive[..., None], pos + dt[:, None, None] * (0.5 * (vel + coast_vel)), 0.0)
        vel = np.where(alive[..., None], coast_vel, vel)
        pos[..., 1] += np.where(alive, lateral[:, None], 0.0)
        taken = np.zeros((b, rows), bool)
        for _ in range(rows):
            pair = cost.reshape(b, -1).argmin(axis=1)
            t, k = pair // rows, pair % rows
            hit = np.isfinite(cost[samples, t, k])
            h, t, k = samples[hit], t[hit], k[hit]
            pos[h, t], vel[h, t], taken[h, k] = det_pos[h, k], det_vel[h, k], True
            cost[h, t, :] = np.inf
            cost[h, :, k] = np.inf
        for k in range(rows):
            free = (~alive).argmax(axis=1)
            new = seen[:, k] & ~taken[:, k] & ~alive[samples, free]
            h, t = samples[new], free[new]
            alive[h, t], pos[h, t], vel[h, t] = True, det_pos[h, k], det_vel[h, k]
        previous = frame
    out = np.zeros((b, 1 + capacity, 5))
    out[:, 0] = previous[:, 0]
    out[:, 1:, 0] = alive
    out[:, 1:, 1:3] = np.where(alive[..., None], pos, 0.0)
    out[:, 1:, 3:5] = np.where(alive[..., None], vel, 0.0)
    return out.astype(np.float32)


def featurize(
    observations: np.ndarray, feature_map: FeatureMap, history: np.ndarray | None = None
) -> np.ndarray:
    """``(B, *spec.shape)`` observations to the network's ``(B, F)`` input.

    ``history``: each sample's earlier observations, ``(B, H, *spec.shape)`` most recent first, or
    ``(B, *spec.shape)`` for the one decision before. An episode's first steps repeat its first
    observation, as a student has just after a reset. Only held lane slots read it, as many frames as
    their ``memory``; without it every earlier frame is the observation itself.
    """
    if feature_map is FeatureMap.RAW:
        return np.asarray(observations, np.float32).reshape(len(observations), -1)
    layout = LAYOUTS[feature_map]
    if not layout.held:
        return lane_slots(observations, layout)
    obs = np.asarray(observations)
    if history is None:
        frames = [obs] * layout.memory
    else:
        history = np.asarray(history)
        if history.ndim == obs.ndim:
            history = history[:, None]
        if history.shape[1] < layout.memory or history.shape[2:] != obs.shape[1:]:
            raise ValueError(
                f"{feature_map.value} holds {layout.memory} earlier frames of {obs.shape[1:]}, "
                f"the history gives {history.shape[1:]}"
            )
        frames = [history[:, m] for m in range(layout.memory)]
    if layout.tracked:
        return lane_slots(track([*frames[::-1], obs]), layout)
    slots = lane_slots(obs, layout)
    return hold(
        slots,
        *(lane_slots(f, layout, lane_shift(obs, f) if layout.aligned else None) for f in frames),
        layout=layout,
    )


def tracks(feature_map: FeatureMap) -> bool:
    """Whether ``feature_map``'s slots read :func:`track` (and so need one decision a second)."""
    layout = LAYOUTS.get(feature_map)
    return layout is not None and layout.tracked


def _is_object_list(spec: FeatureSpec) -> bool:
    """The kinematics sensor's ``(1+K, 5)`` rows: what lane slots read."""
    return spec.sensor == "kinematics" and len(spec.shape) == 2


def default_feature_map(spec: FeatureSpec, *, decision_hz: int) -> FeatureMap:
    """Tracked lane slots for the object-list sensor at one decision a second (what the tracker predicts
    over), held lane slots at other rates, the raw array for the other sensors.

    Why tracked: retrained on the same 15,560 labels with network seeds 0-5 and driven on validation seeds
    200300-200599, tracked slots crashed in 40/1,800 against the held slots' 68/1,800 (exact McNemar over
    the pairs, p = 0.004), and faster (README, status).
    """
    if not _is_object_list(spec):
        return FeatureMap.RAW
    return FeatureMap.TRACKED_LANE_SLOTS if decision_hz == 1 else FeatureMap.HELD_LANE_SLOTS


def check_feature_map(feature_map: FeatureMap, spec: FeatureSpec, *, name: str) -> None:
    """Refuse a lane-slot map on a sensor that is not the kinematics object list (it reads its rows)."""
    if feature_map is not FeatureMap.RAW and not _is_object_list(spec):
        raise PolicyError(f"{name}: student.features {feature_map.value} reads the kinematics object list, "
                          f"not a {spec.sensor} sensor; use raw")  # fmt: skip
