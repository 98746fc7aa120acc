"""What recording costs and how fast logs load, each measured side by side in one run.

1. Overhead: the same expert roll-outs (same seeds, same policy, expert labels) with and
   without the MCAP log, interleaved episode by episode so machine noise hits both sides;
   prints the logging share of the roll-out wall time (the bar: at most 5%).
2. Loading: a log of ``--load-steps`` steps (real roll-out steps, repeated episode by
   episode to reach the size quickly) loaded into training arrays by ``load_dataset``,
   against ``numpy.load`` of the same arrays from ``.npy``; prints steps per second of
   both (the bar: at least 100,000 steps/s from MCAP).

    python benchmarks/logging.py [--episodes 6] [--load-steps 100000]
"""

from __future__ import annotations

import os
import sys

# This file is named like the standard library's logging module, which Python would import from
# here when the script runs: take the script's own folder off the path first.
_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.curdir) != _HERE]

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from drive_il.experts.expert import Expert
from drive_il.recording.dataset import load_dataset
from drive_il.recording.writer import EpisodeInfo, LogWriter
from drive_il.rollout.episode import Recording, run_episode
from drive_il.scenarios import load_scenario
from drive_il.sensors import make_sensor
from drive_il.sim.backend import EgoDriver
from drive_il.sim.factory import make_backend


def overhead(scenario_name: str, episodes: int, folder: Path) -> tuple[float, float]:
    scenario = load_scenario(scenario_name)
    expert = Expert.for_scenario(scenario)
    spec = make_sensor(scenario.sensor).spec
    seeds = scenario.seeds.eval.seeds(episodes)
    plain = logged = 0.0
    with (
        make_backend(scenario) as backend,
        LogWriter(
            folder / "overhead.mcap", scenario=scenario, sensor_spec=spec, backend_version=backend.version
        ) as log,
    ):
        for k, seed in enumerate(seeds):
            order = ("plain", "logged") if k % 2 == 0 else ("logged", "plain")
            for side in order:
                start = time.perf_counter()
                if side == "plain":
                    # Unlogged, but still labelled: the comparison isolates the cost of writing.
                    run_episode(backend, scenario, expert, seed)
                    plain += time.perf_counter() - start
                else:
                    run_episode(backend, scenario, expert, seed, recording=Recording(log=log, labeler=expert))
                    logged += time.perf_counter() - start
    return plain, logged


def loading(scenario_name: str, steps: int, folder: Path) -> tuple[int, float, float]:
    scenario = load_scenario(scenario_name)
    expert = Expert.for_scenario(scenario)
    spec = make_sensor(scenario.sensor).spec
    path = folder / "load.mcap"
    with (
        make_backend(scenario) as backend,
        LogWriter(
            path, scenario=scenario, sensor_spec=spec, backend_version=backend.version, scene=False
        ) as log,
    ):
        # One real expert episode, recorded, then its steps written again until the log is big enough.
        episode_log = run_episode(backend, scenario, expert, 1, recording=Recording(log=log, labeler=expert))
        steps_of_one = log.last_episode_steps
        first_world = steps_of_one[0].world
        written = episode_log.steps
        while written < steps:
            log.start_episode(
                EpisodeInfo(seed=1, policy="expert", ego_driver=EgoDriver.EXTERNAL, labeler="expert"),
                first_world,
            )
            for s in steps_of_one:
                log.step(s)
            log.end_episode(steps_of_one[-1].world, episode_log)
            written += len(steps_of_one)
    start = time.perf_counter()
    data = load_dataset([path])
    mcap_s = time.perf_counter() - start
    np.save(folder / "obs.npy", data.observations)
    np.save(folder / "labels.npy", data.label_meta)
    np.save(folder / "weights.npy", data.weight)
    start = time.perf_counter()
    for name in ("obs", "labels", "weights"):
        np.load(folder / f"{name}.npy")
    npy_s = time.perf_counter() - start
    return len(data), mcap_s, npy_s


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="highway")
    parser.add_argument("--episodes", type=int, default=6)
    parser.add_argument("--load-steps", type=int, default=100_000)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        plain, logged = overhead(args.scenario, args.episodes, folder)
        share = (logged - plain) / logged
        print(
            f"roll-out, {args.episodes} expert episodes each side: plain {plain:.2f} s, logged {logged:.2f} s"
        )
        print(f"logging overhead: {share:.1%} of the logged roll-out's wall time (bar: <= 5%)")
        n, mcap_s, npy_s = loading(args.scenario, args.load_steps, folder)
        print(
            f"loading {n} steps: MCAP {n / mcap_s:,.0f} steps/s ({mcap_s:.2f} s), .npy {n / npy_s:,.0f} steps/s"
        )
        print(f"MCAP loading is {mcap_s / npy_s:.1f}x the .npy time (bar: >= 100,000 steps/s)")


if __name__ == "__main__":
    main()
