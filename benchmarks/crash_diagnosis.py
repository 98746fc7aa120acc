"""Why a student crashed: it re-drives the given seeds while the expert labels every state, without driving.

For each seed it prints how the episode ended. For a collision it also prints the last ``--last``
decisions, each with the student's action, the expert's label there, the safety head's collision
probability for each meta-action (LANE_LEFT, IDLE, LANE_RIGHT, FASTER, SLOWER), and the expert's
safety label for each (1: its best plan starting with that action collides) and that plan's total cost
(the planner's ``action_costs``, which the logs do not keep), then each nearby car
the sensor's frame missed (within 25 m ahead or behind, one lane to either side), and for a tracked student
whether its tracker coasted that car, and the ego's true speed with the car ahead of it in its lane (gap and
speed). Each collision ends with its kind (:func:`crash_kind`), and the last line counts the kinds. Why
the speeds: on validation seeds 202000-202599, 5 of a final DAgger student's 9 crashes were the ego at its
lowest target speed (20 m/s: SLOWER can go no lower) closing for 5 to 14 decisions on a leader at 18-19
m/s, with a car alongside in the one lane it could leave by. The student decides
exactly as it does when it drives: one ``proposal`` per state, so its memory advances once.
Use crash seeds from a run's ``eval/<policy>.json`` (validation seeds for anything tuned on).

    python benchmarks/crash_diagnosis.py logs/demo/policy_6 --seeds 200003,200012 --scenario highway
"""

from __future__ import annotations

import os
import sys

sys.path[:] = [  # benchmarks/logging.py would shadow the standard library's logging
    p for p in sys.path if os.path.abspath(p or os.curdir) != os.path.dirname(os.path.abspath(__file__))
]

import argparse
import enum
from collections import Counter
from dataclasses import dataclass

import numpy as np

from drive_il.cli.options import seed_list
from drive_il.config import SensorKind
from drive_il.errors import DriveILError
from drive_il.experts.factory import make_expert
from drive_il.learning.features import track, tracks
from drive_il.learning.students import META_ACTIONS, Student
from drive_il.policies.base import Observes, Policy
from drive_il.rollout.decision import Decision, Driver
from drive_il.rollout.episode import run_episode
from drive_il.scenarios import load_scenario
from drive_il.sensors.base import others_in_ego_frame
from drive_il.sim.actions import MetaAction
from drive_il.sim.factory import make_backend


@dataclass(frozen=True)
class Step:
    """One decision: what the student did, what the expert would have done, the safety head's view."""

    student: MetaAction
    expert: MetaAction
    collision_probability: np.ndarray
    """``(5,)`` per meta-action, by ``MetaAction`` value."""
    expert_collides: tuple[bool, ...]
    """Per meta-action: the expert's best plan starting with it collides (the hard safety label)."""
    expert_costs: tuple[float, ...]
    """Per meta-action: the total cost of the expert's best plan starting with it (the planner's
    ``action_costs``, not logged): how the expert ranks the actions where every one collides."""
    offset_m: float
    """The sensor's ego lateral offset from its lane centre [m] (positive: to the lane's right)."""
    missed_m: np.ndarray
    """``(M, 3)`` true (dx, dy) [m] of the cars within 25 m ahead or behind and one lane to either side
    that no row of the sensor's frame reports within 3 m of (missed detections), and each one's rank
    by true distance among all other cars (1: nearest). A rank within the sensor's K rows means the
    car was dropped (dropout); beyond K, nearer cars took every row."""
    coasted: tuple[bool, ...] | None
    """Per missed car, whether the tracker's object list (``features.track`` over the last two frames, what a
    tracked student's slots read) has a car within 3 m of it; None for a student without a tracker."""
    ego_speed_mps: float = float("nan")
    """The ego's true speed [m/s]."""
    leader: tuple[float, float] | None = None
    """The nearest car ahead in the ego's lane: its true gap (centre to centre) [m] and speed [m/s]; None
    when the lane ahead is empty."""


def unreported(cars: np.ndarray, vector: np.ndarray) -> np.ndarray:
    """``(N,)`` bool: which of the ``(N, 2+)`` (dx, dy, ...) cars no row of the object list ``vector`` reports
    within 3 m of."""
    rows = vector[1:][vector[1:, 0] > 0.5, 1:3]
    if len(rows) == 0:
        return np.ones(len(cars), bool)
    distance = np.hypot(cars[:, None, 0] - rows[None, :, 0], cars[:, None, 1] - rows[None, :, 1])
    return (distance >= 3.0).all(axis=1)


def leader_in_lane(dx_m: np.ndarray, lane_ids: np.ndarray, speeds_mps: np.ndarray, ego_lane: int):
    """``(gap [m], speed [m/s])`` of the nearest of the other cars (``(N,)`` each: longitudinal offset from the
    ego, lane id, speed) that is ahead of the ego in its lane ``ego_lane``; None when there is none."""
    ahead = (lane_ids == ego_lane) & (dx_m > 0)
    if not ahead.any():
        return None
    k = np.flatnonzero(ahead)[np.argmin(dx_m[ahead])]
    return float(dx_m[k]), float(speeds_mps[k])


BOXED_DECISIONS = 5
"""Decisions in a row at the lowest target speed behind a slower leader that make a crash "boxed"."""


def boxed_run(steps: list[Step], lowest_mps: float, *, tolerance_mps: float = 0.5) -> int:
    """How many of the last ``steps`` in a row had the ego at its lowest target speed (within
    ``tolerance_mps``) behind a slower car in its lane: it closes on that car and cannot slow further."""
    run = 0
    for step in reversed(steps):
        at_lowest = abs(step.ego_speed_mps - lowest_mps) <= tolerance_mps
        if not (at_lowest and step.leader is not None and step.leader[1] < step.ego_speed_mps):
            break
        run += 1
    return run


class CrashKind(enum.StrEnum):
    """What a collision came from, as :func:`crash_kind` reads its decisions."""

    BOXED = "boxed"
    """:data:`BOXED_DECISIONS` or more in a row at the lowest target speed behind a slower leader."""
    HEMMED = "hemmed"
    """The expert's plans say every first action collides at the last decision."""
    MISSED_CAR = "missed car"
    """A nearby car the sensor missed at the last decision."""
    OTHER = "other"


def crash_kind(steps: list[Step], lowest_mps: float | None) -> CrashKind:
    """A collision's kind from its decisions: the first of :class:`CrashKind`'s that matches (boxed needs a
    lowest target speed, ``lowest_mps``)."""
    if lowest_mps is not None and boxed_run(steps, lowest_mps) >= BOXED_DECISIONS:
        return CrashKind.BOXED
    last = steps[-1]
    if last.expert_collides and all(last.expert_collides):
        return CrashKind.HEMMED
    return CrashKind.MISSED_CAR if len(last.missed_m) else CrashKind.OTHER


def missed_cars(vector: np.ndarray, world) -> np.ndarray:
    """The nearby cars of ``world`` the kinematics frame ``vector`` ``(1+K, 5)`` does not report (see ``Step``)."""
    dpos, _ = others_in_ego_frame(world)
    rank = np.argsort(np.argsort(np.hypot(dpos[:, 0], dpos[:, 1]), kind="stable"), kind="stable") + 1
    near = (np.abs(dpos[:, 0]) < 25.0) & (np.abs(dpos[:, 1]) < 6.0)
    ranked = np.column_stack([dpos, rank])[near]
    return ranked[unreported(ranked, vector)]


class Watched(Policy):
    """The student drives; the expert labels each state (its plan is not executed)."""

    observes = Observes.SENSOR_AND_WORLD
    name = "watched"

    def __init__(self, student: Student, expert: Policy) -> None:
        self.student, self.expert, self.steps = student, expert, []
        self.tracked = tracks(student.feature_map)
        self.previous: np.ndarray | None = None

    def reset(self, *, seed: int) -> None:
        self.student.reset(seed=seed)
        self.expert.reset(seed=seed)
        self.steps, self.previous = [], None

    def coasted(self, vector: np.ndarray, missed: np.ndarray) -> tuple[bool, ...] | None:
        """Per missed car, whether the tracker over the last two frames kept it (None without a tracker)."""
        earlier = vector if self.previous is None else self.previous
        self.previous = vector
        if not self.tracked:
            return None
        return tuple(bool(k) for k in ~unreported(missed, track([earlier[None], vector[None]])[0]))

    def choose(self, observation) -> Decision:
        vector, world = observation
        action, out = self.student.proposal(vector)
        label = self.expert.choose(world).label
        risk = 1.0 / (1.0 + np.exp(-out[len(META_ACTIONS) :].astype(np.float64)))
        plan = label.plan
        frame = np.asarray(vector)
        missed = missed_cars(frame, world)
        v, ego = world.vehicles, world.ego
        others = np.arange(len(v)) != ego
        dpos, _ = others_in_ego_frame(world)
        leader = leader_in_lane(dpos[:, 0], v.lane_id[others], v.speed_mps[others], int(v.lane_id[ego]))
        self.steps.append(
            Step(
                action,
                label.action,
                risk,
                plan.action_collides if plan else (),
                plan.action_costs if plan else (),
                float(frame[0, 2]),
                missed,
                self.coasted(frame, missed),
                float(v.speed_mps[ego]),
                leader,
            )
        )
        return Decision(action=action, driver=Driver.STUDENT)


def step_line(step: Step, before: int) -> str:
    """One decision ``before`` decisions ahead of the collision: actions, the head's and the expert's view."""
    costs = " ".join(f"{c:.1f}" for c in step.expert_costs)
    ahead = (
        "none ahead" if step.leader is None else f"leader {step.leader[0]:+.1f} m at {step.leader[1]:.1f} m/s"
    )
    return (f"  t-{before}: student {step.student.name:<10} expert {step.expert.name:<10} collision p "
            f"{np.round(step.collision_probability, 2)} expert's best plan collides "
            f"{np.array(step.expert_collides, int)} costs [{costs}] offset {step.offset_m:+.1f} m; "
            f"ego {step.ego_speed_mps:.1f} m/s, {ahead}")  # fmt: skip


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("student", help="a student folder with a safety head")
    ap.add_argument("--seeds", type=seed_list, required=True, help="comma-separated seeds")
    ap.add_argument("--scenario", default="highway")
    ap.add_argument("--last", type=int, default=3, help="decisions shown before each collision")
    args = ap.parse_args()
    try:
        scenario = load_scenario(args.scenario)
        student = Student.load(args.student, scenario=scenario)
    except DriveILError as e:
        print(e, file=sys.stderr)
        return 2
    if scenario.sensor.type is not SensorKind.KINEMATICS:
        print(
            f"{args.scenario}: sensor {scenario.sensor.type.value}: this reads the kinematics object list",
            file=sys.stderr,
        )
        return 2
    watched = Watched(student, make_expert(scenario))
    rows = scenario.sensor.vehicles
    speeds = scenario.action.target_speeds_mps
    lowest = min(speeds) if speeds else None
    kinds: Counter[CrashKind] = Counter()
    with make_backend(scenario) as backend:
        for seed in args.seeds:
            record = run_episode(backend, scenario, watched, seed)
            print(f"seed {seed}: {record.outcome.value} after {len(watched.steps)} decisions")
            if not record.collided:
                continue
            for k, step in enumerate(watched.steps[-args.last :]):
                print(step_line(step, min(args.last, len(watched.steps)) - k))
                for m, (dx, dy, rank) in enumerate(step.missed_m):
                    why = (
                        "within its rows: dropped" if rank <= rows else f"beyond its {rows} rows (or dropped)"
                    )
                    if step.coasted is not None:
                        why += "; the tracker coasted it" if step.coasted[m] else "; the tracker lost it too"
                    print(f"        the sensor missed a car at dx {dx:+.1f} m, dy {dy:+.1f} m, "
                          f"rank {int(rank)} by distance, {why}")  # fmt: skip
            kind = crash_kind(watched.steps, lowest)
            kinds[kind] += 1
            boxed = boxed_run(watched.steps, lowest) if lowest is not None else 0
            print(
                f"  kind: {kind.value} ({boxed} decisions in a row at the lowest target speed behind a slower leader)"
            )
    print("collisions by kind: " + (", ".join(f"{k.value} {n}" for k, n in kinds.most_common()) or "none"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
