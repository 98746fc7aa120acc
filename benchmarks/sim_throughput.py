"""Decision steps per second of each highway scenario: drive-il's backend against raw highway-env.

Both run side by side in one process, interleaved round by round, on the same
seeds and the same fixed action sequence, so the printed ratio (wrapper
overhead: world extraction, events) is meaningful on a noisy machine even
when the absolute rates are not.

    python benchmarks/sim_throughput.py [--episodes 3] [--scenarios highway,merge]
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

import gymnasium as gym
import numpy as np

from drive_il.scenarios import load_scenario, shipped_scenarios
from drive_il.sim.actions import ActionSpace, ContinuousAction, MetaAction
from drive_il.sim.factory import make_backend
from drive_il.sim.highway import _env_config


def _actions(space: ActionSpace, n: int, rng: np.random.Generator) -> list:
    if space is ActionSpace.DISCRETE_META:
        return [MetaAction(int(a)) for a in rng.choice([1, 1, 1, 3, 4], size=n)]
    return [ContinuousAction(float(a), 0.0) for a in rng.uniform(-1, 1, size=n)]


def _raw(env, seed: int, actions: list) -> int:
    env.reset(seed=seed)
    for i, action in enumerate(actions, 1):
        a = int(action) if isinstance(action, MetaAction) else np.array([action.acceleration_mps2 / 5, 0.0])
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            return i
    return len(actions)


def _wrapped(backend, seed: int, actions: list) -> int:
    backend.reset(seed)
    for i, action in enumerate(actions, 1):
        if backend.step(action).done:
            return i
    return len(actions)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=4)
    highway = [n for n, p in shipped_scenarios().items() if load_scenario(p).road is not None]
    parser.add_argument("--scenarios", default=",".join(highway))  # SUMO: benchmarks/sumo_throughput.py
    args = parser.parse_args()
    print(f"{'scenario':<20} {'raw steps/s':>12} {'drive-il steps/s':>17} {'overhead':>9}")
    for name in args.scenarios.split(","):
        scenario = load_scenario(name)
        env = gym.make(scenario.road.env_id, config=_env_config(scenario.road, scenario.action)).unwrapped
        backend = make_backend(scenario)
        rng = np.random.default_rng(0)
        raw_t = wrap_t = 0.0
        raw_n = wrap_n = 0
        for k in range(args.episodes):
            seed = scenario.seeds.eval.start + k
            actions = _actions(scenario.action.space, scenario.road.decisions_per_episode, rng)
            # Alternate which goes first so cache warmth and drift favour neither side.
            for side in ("raw", "wrapped") if k % 2 == 0 else ("wrapped", "raw"):
                start = time.perf_counter()
                if side == "raw":
                    raw_n += _raw(env, seed, actions)
                    raw_t += time.perf_counter() - start
                else:
                    wrap_n += _wrapped(backend, seed, actions)
                    wrap_t += time.perf_counter() - start
        raw_rate, wrap_rate = raw_n / raw_t, wrap_n / wrap_t
        print(f"{name:<20} {raw_rate:>12.1f} {wrap_rate:>17.1f} {raw_rate / wrap_rate - 1:>8.1%}")
        backend.close()
        env.close()


if __name__ == "__main__":
    main()
