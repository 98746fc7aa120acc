"""The expert's planner on the student's information, side by side with the expert (and a student).

    python benchmarks/expert_on_sensor.py SCENARIO --start 200000 --episodes 400 [--ablations] [--student DIR]

Every policy drives the same seeds; each line is its collisions (Wilson 95%) and mean speed, and the exact
McNemar test against the expert. ``expert-on-sensor`` plans on what the student's kinematics sensor reveals
(:mod:`drive_il.experts.on_sensor`): the realizability gap from the expert's side. ``--ablations`` adds the
planner with one or more of the sensor's limits lifted, to tell apart what each costs. ``--student`` adds a
trained student and pairs it with ``expert-on-sensor`` too: the learned policy against a planner on its own
inputs. Validation seeds for anything tuned on.
"""

from __future__ import annotations

import os
import sys

sys.path[:] = [  # benchmarks/logging.py would shadow the standard library's logging
    p for p in sys.path if os.path.abspath(p or os.curdir) != os.path.dirname(os.path.abspath(__file__))
]

import argparse
from functools import partial

from drive_il.config import Scenario
from drive_il.errors import DriveILError
from drive_il.evaluation.paired import compare_collisions
from drive_il.evaluation.side_by_side import side_by_side
from drive_il.experts.factory import make_expert
from drive_il.experts.on_sensor import ExpertOnSensor, make_expert_on_sensor
from drive_il.learning.students import student_factory
from drive_il.rollout.executors import InProcess, ProcessPool
from drive_il.rollout.heartbeat import to_stderr
from drive_il.scenarios import load_scenario
from drive_il.sensors.revealed import STUDENTS_VIEW, Reveal

ON_SENSOR = "expert-on-sensor"
ABLATIONS = {
    "  without the tracker": Reveal(track=False),
    "  without dropouts": Reveal(dropout=False),
    "  without noise": Reveal(noise=False),
    "  the 5 nearest, exact, every decision": Reveal(noise=False, dropout=False),
    "  every car, noisy, every decision": Reveal(dropout=False, nearest=False),
    "  every car, exact: intentions hidden only": Reveal(noise=False, dropout=False, nearest=False),
    "  with the intentions": Reveal(hide_intentions=False),
}
"""Each lifts some of the sensor's limits (``Reveal``'s fields); the others stay the student's."""


def _on_sensor(what: Reveal, scenario: Scenario) -> ExpertOnSensor:
    return make_expert_on_sensor(scenario, what=what)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario")
    ap.add_argument("--start", type=int, required=True, help="first seed (validation: 200000+)")
    ap.add_argument("--episodes", type=int, default=400)
    ap.add_argument("--ablations", action="store_true", help="also the planner with each limit lifted")
    ap.add_argument(
        "--student", help="a student folder to drive the same seeds and pair with expert-on-sensor"
    )
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    try:
        scenario = load_scenario(args.scenario)
        make_expert_on_sensor(scenario)  # refuses a scenario without a kinematics sensor, before any driving
        student = student_factory(args.student) if args.student else None
        if student is not None:
            student(scenario)  # refuses a student trained for another sensor, before any driving
    except DriveILError as exc:
        print(exc, file=sys.stderr)
        return 2
    policies = [("expert", make_expert), (ON_SENSOR, partial(_on_sensor, STUDENTS_VIEW))]
    if args.ablations:
        policies += [(name, partial(_on_sensor, what)) for name, what in ABLATIONS.items()]
    if student is not None:
        policies.append(("student " + args.student, student))
    seeds = list(range(args.start, args.start + args.episodes))
    executor = ProcessPool(workers=args.workers) if args.workers > 1 else InProcess()
    driven = {}
    with executor:
        for d in side_by_side(scenario, policies, seeds, executor=executor, on_event=to_stderr):
            driven[d.name] = d
            print(d.line, flush=True)
    if student is not None:
        name = policies[-1][0]
        c = compare_collisions(name, ON_SENSOR, driven[name].collided, driven[ON_SENSOR].collided)
        print(
            f"the student against {ON_SENSOR}: only the student crashed on {c.only_a}, only the planner on "
            f"{c.only_b}, McNemar p = {c.p_value:.3f}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
