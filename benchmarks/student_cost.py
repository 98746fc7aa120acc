"""Decision cost at test time: a student against the expert, side by side, batch size 1, CPU.

Measured as the run report measures it (drive_il.evaluation.decision_time): each drives the same
evaluation seeds in turn, episode by episode in this process, and the runner times one act() per
decision (the student from its sensor's array, features and safety veto included; the expert from
the privileged world; the simulator excluded). The ratio is the point (bars: student <= 0.2 ms per
decision, >= 1000x cheaper than the expert). With the ecosystem extra installed it also times the same
student exported to ONNX (``drive-il export onnx``) and run by onnxruntime (one thread, batch 1), timed
the same way, beside the student's line. For reference it also prints what 200 back-to-back
repeats of one recorded state cost the student, how this script used to time it: warm caches that no
decision made while driving finds, 7-10x cheaper.

    python benchmarks/student_cost.py [--episodes 5] [--student RUN_DIR/policy_4]
"""

from __future__ import annotations

import os
import sys

# benchmarks/logging.py shares its name with the standard library module; when a script here
# runs, its folder comes first on the path, so take it off before anything imports logging.
sys.path[:] = [
    p for p in sys.path if os.path.abspath(p or os.curdir) != os.path.dirname(os.path.abspath(__file__))
]

import argparse
import tempfile
import time
from pathlib import Path

from drive_il.errors import PolicyError
from drive_il.evaluation.decision_time import time_decisions
from drive_il.experts.expert import Expert
from drive_il.learning.bc import train_student
from drive_il.learning.students import Student
from drive_il.policies.base import Observes, Policy
from drive_il.recording.dataset import load_dataset
from drive_il.recording.writer import LogWriter
from drive_il.rollout.decision import Decision, Driver
from drive_il.rollout.episode import Recording, run_episode
from drive_il.scenarios import load_scenario
from drive_il.sensors import make_sensor
from drive_il.sim.actions import MetaAction
from drive_il.sim.factory import make_backend


def onnx_policy(student: Student, path: Path) -> Policy | None:
    """``student`` exported to ``path`` and driven by onnxruntime; None without the ecosystem extra."""
    try:
        from drive_il.learning.onnx_export import OnnxStudent, require_onnx, write_onnx

        require_onnx()
    except PolicyError:
        return None
    return OnnxStudent(write_onnx(student, path), student)


def onnx_version() -> str:
    import onnxruntime

    return onnxruntime.__version__


class Constant(Policy):
    """The cheapest policy the loop can time: it reads the sensor's array and keeps IDLE. Its decision
    time is the loop's floor (the timer, the call, a :class:`Decision`, caches cold after the simulator)."""

    name = "constant"
    observes = Observes.SENSOR

    def choose(self, observation) -> Decision:
        return Decision(action=MetaAction.IDLE, driver=Driver.REFERENCE)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="highway")
    parser.add_argument("--episodes", type=int, default=5, help="evaluation seeds each policy drives")
    parser.add_argument("--student", help="a student folder (default: train a small one here)")
    parser.add_argument("--states", type=int, default=60, help="recorded states (training, reference)")
    parser.add_argument("--repeats", type=int, default=200, help="back-to-back repeats per state (reference)")
    args = parser.parse_args()
    scenario = load_scenario(args.scenario)
    expert = Expert.for_scenario(scenario)
    worlds, observations = [], []
    with tempfile.TemporaryDirectory() as tmp:
        log_path = Path(tmp) / "states.mcap"
        with make_backend(scenario) as backend, LogWriter(
            log_path, scenario=scenario, sensor_spec=make_sensor(scenario.sensor).spec,
            backend_version=backend.version, scene=False,
        ) as log:  # fmt: skip
            seed = scenario.seeds.eval.start
            while len(worlds) < args.states:
                run_episode(backend, scenario, expert, seed, recording=Recording(log=log, labeler=expert))
                for step in log.last_episode_steps:
                    worlds.append(step.world)
                    observations.append(step.observation)
                seed += 1
        student = (
            Student.load(args.student, scenario=scenario)
            if args.student
            else train_student(load_dataset([log_path]), scenario=scenario, name="bench").student
        )
        policies = {"expert": expert, "student": student, "floor": Constant()}
        onnx = onnx_policy(student, Path(tmp) / "student.onnx")
        if onnx is not None:
            policies["onnx"] = onnx
        seeds = scenario.seeds.eval.seeds(args.episodes)
        timing = time_decisions(scenario, policies, seeds)
    e, s, floor = timing["expert"], timing["student"], timing["floor"]
    print(
        f"{args.episodes} episodes of {scenario.name} (seeds {seeds[0]}..{seeds[-1]}), batch 1, CPU, serial"
    )
    print(f"expert  {e.decision_ms_mean:9.3f} ms per decision (p95 {e.decision_ms_p95:.3f}, {e.steps} decisions,"
          f" {expert.planner.candidates} candidates)")  # fmt: skip
    print(f"student {s.decision_ms_mean:9.4f} ms per decision (p95 {s.decision_ms_p95:.4f}, {s.steps} decisions,"
          f" MLP {student.hidden}{f' x {len(student.members)} networks' if len(student.members) > 1 else ''}, compiled)")  # fmt: skip
    if "onnx" in timing:
        o = timing["onnx"]
        print(f"onnx    {o.decision_ms_mean:9.4f} ms per decision (p95 {o.decision_ms_p95:.4f}, {o.steps} decisions,"
              f" the same student in onnxruntime {onnx_version()}, 1 thread)")  # fmt: skip
    else:
        print("onnx    not timed: onnxruntime is not installed (pip install -e '.[ecosystem]')")
    print(f"floor   {floor.decision_ms_mean:9.4f} ms per decision (p95 {floor.decision_ms_p95:.4f}): a policy that"
          " reads the sensor's array and returns IDLE, timed the same way")  # fmt: skip
    print(f"student is {e.decision_ms_mean / s.decision_ms_mean:,.0f}x cheaper (bars: <= 0.2 ms, >= 1000x);"
          f" the floor policy would be {e.decision_ms_mean / floor.decision_ms_mean:,.0f}x")  # fmt: skip
    student.reset(seed=0)
    start = time.perf_counter()
    for obs in observations[: args.states]:
        for _ in range(args.repeats):
            student.act(obs)
    warm_ms = 1e3 * (time.perf_counter() - start) / (args.repeats * min(args.states, len(observations)))
    print(f"reference: {args.repeats} back-to-back repeats of each of {min(args.states, len(observations))} recorded "
          f"states, {warm_ms:.4f} ms per call (warm caches: not a decision's cost)")  # fmt: skip


if __name__ == "__main__":
    main()
