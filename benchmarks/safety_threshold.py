"""A trained student's safety veto re-tuned without retraining: collisions and speed per threshold, paired.

Each item of ``--thresholds`` is ``LANE,OTHER`` or ``LANE,OTHER,FALLBACK``: the collision probability
above which the safety head vetoes a lane change (LANE) or any other meta-action (OTHER), and what it does
when it vetoes every action (``least_risky``, the default, or ``policy``: see ``VetoFallback``); a student
ships one threshold for all (``student.safety_threshold``), which is ``X,X``. Every item drives the same seeds, and each one after the
first is paired with the first (exact McNemar on the seeds only one of them crashed on). The veto here runs
in numpy on the student's head outputs (``Student.proposal``, then :func:`~drive_il.learning.veto.veto`,
the rule the C kernel applies) with per-action limits, for tuning only. ``--ensemble-veto max`` first combines an
ensemble's members by their highest collision probability instead of the mean (``student.ensemble_veto``); a
shipped student's ``lane_change_threshold`` and ``safety_threshold`` are its LANE and OTHER. Validation seeds,
unless a final measurement is meant.

    nice -n 10 python benchmarks/safety_threshold.py logs/demo/policy_6 --start 200300 --episodes 300 \\
        --thresholds "0.05,0.05;0.02,0.05;0.05,0.05,policy" --workers 2
    python benchmarks/safety_threshold.py logs/demo/policy_6 --start 200300 --episodes 600 \
        --ensemble-veto max --thresholds "0.05,0.3;0.05,0.2"
"""

from __future__ import annotations

import os
import sys

sys.path[:] = [  # benchmarks/logging.py would shadow the standard library's logging
    p for p in sys.path if os.path.abspath(p or os.curdir) != os.path.dirname(os.path.abspath(__file__))
]

import argparse
import dataclasses
from dataclasses import dataclass
from functools import partial

import numpy as np

from drive_il.config import FeatureMap, Scenario
from drive_il.config_student import EnsembleVeto
from drive_il.evaluation.side_by_side import side_by_side
from drive_il.learning.features import LAYOUTS
from drive_il.learning.students import Student
from drive_il.learning.veto import META_ACTIONS, VetoFallback, per_action_thresholds, veto
from drive_il.policies.base import Observes, Policy
from drive_il.rollout.decision import Decision, Driver
from drive_il.rollout.executors import InProcess, ProcessPool
from drive_il.rollout.heartbeat import to_stderr
from drive_il.scenarios import load_scenario


class PerActionVeto(Policy):
    """A student whose veto has one limit for lane changes and one for the other meta-actions."""

    observes = Observes.SENSOR

    def __init__(self, student: Student, item: Item) -> None:
        self.student, self.name, self.fallback = student, item.name, item.fallback
        self.thresholds = per_action_thresholds(item.other, lane=item.lane)

    def reset(self, *, seed: int) -> None:
        self.student.reset(seed=seed)

    def choose(self, observation: np.ndarray) -> Decision:
        _, out = self.student.proposal(observation)
        n = len(META_ACTIONS)
        k = int(
            veto(out[None, :n], out[None, n:], threshold=self.thresholds, when_all_vetoed=self.fallback)[0]
        )
        return Decision(action=META_ACTIONS[k], driver=Driver.STUDENT)


@dataclass(frozen=True)
class Item:
    """One veto setting to drive: thresholds for lane changes and the other actions, and the fallback."""

    lane: float
    other: float
    fallback: VetoFallback = VetoFallback.LEAST_RISKY

    @property
    def name(self) -> str:
        extra = "" if self.fallback is VetoFallback.LEAST_RISKY else f", all vetoed: {self.fallback.value}"
        return f"lane {self.lane:g}, other {self.other:g}{extra}"


def _policy(
    folder: str,
    item: Item,
    features: FeatureMap | None,
    ensemble_veto: EnsembleVeto | None,
    scenario: Scenario,
) -> Policy:
    student = Student.load(folder, scenario=scenario)
    if features is not None:
        student = dataclasses.replace(student, feature_map=features)
    if ensemble_veto is not None:
        student = dataclasses.replace(student, ensemble_veto=ensemble_veto)
    return PerActionVeto(student, item)


def _width_problem(student: Student, features: FeatureMap) -> str | None:
    """Why ``student`` cannot drive on ``features`` (its first layer reads another width), or None."""
    own, other = LAYOUTS.get(student.feature_map), LAYOUTS.get(features)
    if own is None or other is None or own.inputs != other.inputs:
        return f"--features {features.value}: not the width of the student's {student.feature_map.value} features"
    return None


def _items(text: str) -> list[Item]:
    items = []
    for part in text.split(";"):
        fields = part.split(",")
        try:
            lane, other = (float(x) for x in fields[:2])
            fallback = VetoFallback(fields[2]) if len(fields) == 3 else VetoFallback.LEAST_RISKY
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{part!r}: expected LANE,OTHER or LANE,OTHER,FALLBACK "
                f"(fallback: {', '.join(f.value for f in VetoFallback)})"
            ) from None
        if len(fields) > 3 or not (0 < lane < 1 and 0 < other < 1):
            raise argparse.ArgumentTypeError(f"{part!r}: two probabilities in (0, 1), then a fallback")
        items.append(Item(lane, other, fallback))
    return items


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("student", help="a student folder with a safety head")
    ap.add_argument("--scenario", default="highway")
    ap.add_argument("--start", type=int, required=True, help="first seed (validation: 200000+)")
    ap.add_argument("--episodes", type=int, default=300)
    ap.add_argument(
        "--thresholds",
        type=_items,
        required=True,
        help='"LANE,OTHER[,FALLBACK];..."; the first is the baseline',
    )
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument(
        "--features",
        type=FeatureMap,
        help="drive with this feature map instead of the student's own (same width, e.g. held2_lane_slots "
        "for a held_lane_slots student: a longer memory without retraining)",
    )
    ap.add_argument(
        "--ensemble-veto",
        type=EnsembleVeto,
        help="combine an ensemble's collision probabilities this way instead of the student's own (mean, max)",
    )
    args = ap.parse_args()
    scenario = load_scenario(args.scenario)
    problem = args.features and _width_problem(Student.load(args.student, scenario=scenario), args.features)
    if problem:
        print(problem, file=sys.stderr)
        return 2
    seeds = list(range(args.start, args.start + args.episodes))
    executor = ProcessPool(workers=args.workers) if args.workers > 1 else InProcess()
    policies = [
        (item.name, partial(_policy, args.student, item, args.features, args.ensemble_veto))
        for item in args.thresholds
    ]
    with executor:
        for driven in side_by_side(scenario, policies, seeds, executor=executor, on_event=to_stderr):
            print(driven.line, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
