"""Episodes per second with 1 and 2 workers, on the process pool and on a local Ray, side by side.

Each executor is opened once and warmed up (every worker drives one episode, importing torch
and the simulator), then drives the same evaluation seeds; the configurations take turns,
round after round, and each keeps its best round, so that a noisy shared machine slows them
alike. The in-process run is the reference every ratio is read against. Bar: 2 workers reach
at least 1.8x the episodes per second of 1, on each executor. Each episode is a job of its own,
so the last episodes of a round may leave one worker idle; Ray runs its workers at nice 15
(Ray's ``worker_niceness``), so on a busy machine they yield to other work where pool workers
do not (``RAY_worker_niceness=0`` makes them compete alike).

    python benchmarks/rollout_scaling.py [--episodes 24] [--rounds 2] [--scenario highway] [--policy expert]
"""

from __future__ import annotations

import os
import sys

# benchmarks/logging.py shares its name with the standard library module; when a script here
# runs, its folder comes first on the path, so take it off before anything imports logging
# (Ray hands this path to its workers too).
sys.path[:] = [
    p for p in sys.path if os.path.abspath(p or os.curdir) != os.path.dirname(os.path.abspath(__file__))
]

import argparse
import contextlib
import logging
import time
from collections.abc import Callable

from drive_il.policies.registry import policy_factory
from drive_il.rollout.executors import Executor, InProcess, ProcessPool
from drive_il.rollout.runner import run_episodes
from drive_il.scenarios import load_scenario

BAR = 1.8
"""Episodes per second of 2 workers over 1, on the same executor."""


def configurations() -> dict[str, Callable[[], Executor]]:
    from drive_il.rollout.ray_actors import RayActors

    return {
        "in-process": InProcess,
        "pool x1": lambda: ProcessPool(workers=1),
        "pool x2": lambda: ProcessPool(workers=2),
        "ray x1": lambda: RayActors(workers=1),
        "ray x2": lambda: RayActors(workers=2),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="highway")
    parser.add_argument("--policy", default="expert")
    parser.add_argument("--episodes", type=int, default=24, help="episodes per configuration and round")
    parser.add_argument("--rounds", type=int, default=2)
    args = parser.parse_args()
    scenario = load_scenario(args.scenario)
    factory = policy_factory(args.policy)
    seeds = scenario.seeds.eval.seeds(args.episodes)
    load_before = os.getloadavg()[0]

    import ray

    ray.init(
        num_cpus=max(3, os.cpu_count() or 1),  # logical: ray x1 and ray x2 hold 3 actors at once
        include_dashboard=False,
        logging_level=logging.ERROR,
        log_to_driver=False,
    )
    best: dict[str, float] = {}
    startup: dict[str, float] = {}
    with contextlib.ExitStack() as stack:
        executors = {}
        for name, open_ in configurations().items():
            start = time.perf_counter()
            executors[name] = stack.enter_context(open_())
            run_episodes(scenario, factory, seeds[: executors[name].workers], executor=executors[name])
            startup[name] = time.perf_counter() - start
        for _ in range(args.rounds):
            for name, executor in executors.items():
                start = time.perf_counter()
                run_episodes(scenario, factory, seeds, executor=executor)
                best[name] = max(best.get(name, 0.0), len(seeds) / (time.perf_counter() - start))
    ray.shutdown()

    reference = best["in-process"]
    print(
        f"{scenario.name} / {args.policy}: {len(seeds)} episodes per round, best of {args.rounds} rounds, "
        f"{os.cpu_count()} CPUs, load average {load_before:.1f} before and {os.getloadavg()[0]:.1f} after"
        " (other work on these CPUs caps what 2 workers can gain)"
    )
    print(f"{'executor':<12} {'start [s]':>9} {'episodes/s':>10} {'vs in-process':>13}")
    for name, rate in best.items():
        print(f"{name:<12} {startup[name]:>9.1f} {rate:>10.3f} {rate / reference:>12.2f}x")
    failed = False
    for kind in ("pool", "ray"):
        ratio = best[f"{kind} x2"] / best[f"{kind} x1"]
        verdict = "PASS" if ratio >= BAR else "FAIL"
        failed |= ratio < BAR
        print(f"{verdict}  {kind}: 2 workers / 1 = {ratio:.2f}x (bar {BAR}x)")
    print(f"ray / pool at 2 workers: {best['ray x2'] / best['pool x2']:.2f}x")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
