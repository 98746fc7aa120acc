"""Decision steps per second of each highway-env scenario: the fast engine against stock highway-env.

Both engines run side by side in one process, interleaved episode by episode (which goes
first alternates), on the same seeds and the same fixed action sequence, through drive-il's
backend, so the printed speed-up is meaningful on a noisy machine even when the absolute
rates are not. Times are the process's CPU time, and each episode counts its best of
``--repeats`` runs per engine, so other work on the machine counts less. Then the same
episodes (and ``--verify-seeds`` more) are re-driven with every vehicle's state recorded after
every simulation step, and the two engines' traces must be equal byte for byte: a speed-up
with different trajectories would not count.

    python benchmarks/sim_throughput.py [--episodes 6] [--repeats 3] [--verify-seeds 20] [--scenarios highway,merge]

Bars (issue 12): at least 5x stock on highway-dense and 3x on highway, merge and roundabout.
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
import time

import numpy as np

from drive_il.config import Engine
from drive_il.policies.base import Observes, Policy
from drive_il.rollout.decision import Decision, Driver
from drive_il.rollout.engine_check import trace_episode, with_engine
from drive_il.scenarios import load_scenario, shipped_scenarios
from drive_il.sim.actions import ActionSpace, ContinuousAction, MetaAction
from drive_il.sim.factory import make_backend

BARS = {"highway-dense": 5.0, "highway": 3.0, "merge": 3.0, "roundabout": 3.0}


class FixedActions(Policy):
    """Replays one action sequence, whatever it sees (the benchmark's driver)."""

    name = "fixed"
    observes = Observes.WORLD

    def __init__(self, actions: list) -> None:
        self._actions, self._k = actions, 0

    def reset(self, *, seed: int) -> None:
        self._k = 0

    def choose(self, observation) -> Decision:
        self._k += 1
        return Decision(action=self._actions[(self._k - 1) % len(self._actions)], driver=Driver.REFERENCE)


def _actions(space: ActionSpace, n: int, rng: np.random.Generator) -> list:
    if space is ActionSpace.DISCRETE_META:
        return [MetaAction(int(a)) for a in rng.choice([1, 1, 1, 3, 4], size=n)]
    return [ContinuousAction(float(a), 0.0) for a in rng.uniform(-1, 1, size=n)]


def _drive(backend, seed: int, actions: list) -> int:
    backend.reset(seed)
    for i, action in enumerate(actions, 1):
        if backend.step(action).done:
            return i
    return len(actions)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=6, help="timed episodes per engine and scenario")
    parser.add_argument(
        "--repeats", type=int, default=3, help="each episode's time is its best of this many runs"
    )
    parser.add_argument(
        "--verify-seeds", type=int, default=20, help="further seeds whose traces are compared"
    )
    highway = [n for n, p in shipped_scenarios().items() if load_scenario(p).road is not None]
    parser.add_argument("--scenarios", default=",".join(highway))  # SUMO: benchmarks/sumo_throughput.py
    args = parser.parse_args()
    print(
        f"{'scenario':<20} {'stock steps/s':>13} {'fast steps/s':>13} {'speed-up':>9} {'bar':>5} "
        f"{'identical episodes':>19}"
    )
    for name in args.scenarios.split(","):
        scenario = load_scenario(name)
        engines = {e: with_engine(scenario, e) for e in Engine}
        backends = {e: make_backend(s) for e, s in engines.items()}
        rng = np.random.default_rng(0)
        plans = [
            (
                scenario.seeds.train.start + 2000 + k,
                _actions(scenario.action.space, scenario.road.decisions_per_episode, rng),
            )
            for k in range(args.episodes)
        ]
        best = {e: [float("inf")] * len(plans) for e in Engine}
        steps = [0] * len(plans)
        for repeat in range(args.repeats):
            for k, (seed, actions) in enumerate(plans):
                # Alternate which goes first so cache warmth and drift favour neither side.
                first_stock = (repeat + k) % 2 == 0
                for engine in (Engine.STOCK, Engine.FAST) if first_stock else (Engine.FAST, Engine.STOCK):
                    start = time.process_time()
                    steps[k] = _drive(backends[engine], seed, actions)
                    best[engine][k] = min(best[engine][k], time.process_time() - start)
        for backend in backends.values():
            backend.close()
        for k in range(args.verify_seeds):
            seed = scenario.seeds.train.start + 3000 + k
            plans.append((seed, _actions(scenario.action.space, scenario.road.decisions_per_episode, rng)))
        same = sum(
            trace_episode(engines[Engine.STOCK], FixedActions(actions), seed).first_difference(
                trace_episode(engines[Engine.FAST], FixedActions(actions), seed)
            )
            is None
            for seed, actions in plans
        )
        stock_rate = sum(steps) / sum(best[Engine.STOCK])
        fast_rate = sum(steps) / sum(best[Engine.FAST])
        bar = f"{BARS[name]:.0f}x" if name in BARS else "-"
        print(
            f"{name:<20} {stock_rate:>13.1f} {fast_rate:>13.1f} {fast_rate / stock_rate:>8.2f}x {bar:>5} "
            f"{same:>11}/{len(plans)}"
        )


if __name__ == "__main__":
    main()
