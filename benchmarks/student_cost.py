"""Decision cost at test time: a student against the expert, side by side, batch size 1, CPU.

Both decide on the same recorded states (the student from its sensor's array, the expert
from the privileged world), interleaved in blocks so machine noise hits both; the ratio is
the point (bars: student <= 0.2 ms per decision, >= 1000x cheaper than the expert).

    python benchmarks/student_cost.py [--states 60] [--student RUN_DIR/policy_4]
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

from drive_il.experts.expert import Expert
from drive_il.learning.bc import train_student
from drive_il.learning.students import Student
from drive_il.recording.dataset import load_dataset
from drive_il.recording.writer import LogWriter
from drive_il.rollout.episode import Recording, run_episode
from drive_il.scenarios import load_scenario
from drive_il.sensors import make_sensor
from drive_il.sim.factory import make_backend


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="highway")
    parser.add_argument("--states", type=int, default=60)
    parser.add_argument("--student", help="a student folder (default: train a small one here)")
    parser.add_argument("--repeats", type=int, default=200, help="student decisions per state")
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
    worlds, observations = worlds[: args.states], observations[: args.states]
    expert_s = student_s = 0.0
    for world, obs in zip(worlds, observations, strict=True):
        start = time.perf_counter()
        expert.act(world)
        expert_s += time.perf_counter() - start
        start = time.perf_counter()
        for _ in range(args.repeats):
            student.act(obs)
        student_s += (time.perf_counter() - start) / args.repeats
    n = len(worlds)
    expert_ms, student_ms = 1e3 * expert_s / n, 1e3 * student_s / n
    print(f"{n} states of {scenario.name}, batch 1, CPU, interleaved")
    print(f"expert  {expert_ms:9.3f} ms per decision ({expert.planner.candidates} candidates)")
    print(f"student {student_ms:9.4f} ms per decision (MLP {student.hidden}, numpy)")
    print(f"student is {expert_ms / student_ms:,.0f}x cheaper (bars: <= 0.2 ms, >= 1000x)")


if __name__ == "__main__":
    main()
