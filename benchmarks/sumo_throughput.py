"""Decisions per second of the SUMO backend against raw ``libsumo.simulationStep`` calls, same run.

Both drive the same scenario (default ``sumo-highway``: about 100 vehicles) from the
same seeds, interleaved episode by episode. The raw side loads SUMO with the backend's
own arguments, inserts the ego the same way and then only calls ``simulationStep``
(SUMO drives the ego); the drive-il side steps the backend with a fixed meta-action
sequence, so its extra cost is the ego's kinematics and ``moveToXY`` every SUMO step,
the per-step event checks and the World built at each decision. The printed overhead
is what the wrapper costs on top of SUMO itself.

    python benchmarks/sumo_throughput.py [--episodes 4] [--scenario sumo-highway]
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

import libsumo
import numpy as np

from drive_il.scenarios import load_scenario
from drive_il.sim.actions import MetaAction
from drive_il.sim.factory import make_backend
from drive_il.sim.sumo import CONTEXT_RANGE_M, _Simulation


def _raw(backend, seed: int, decisions: int, steps_per_decision: int) -> tuple[int, float, int]:
    """Decisions driven by bare simulationStep calls after the same reset; returns (n, seconds, vehicles)."""
    backend.reset(seed)  # same load and ego entry as the backend, not timed
    _Simulation.owner = None  # the raw loop below owns the simulation now
    for vid in libsumo.vehicle.getIDList():  # bare SUMO: no subscriptions either
        libsumo.vehicle.unsubscribe(vid)
    libsumo.vehicle.unsubscribeContext("ego", libsumo.constants.CMD_GET_VEHICLE_VARIABLE, CONTEXT_RANGE_M)
    libsumo.simulation.unsubscribe("")
    start = time.perf_counter()
    for _ in range(decisions * steps_per_decision):
        libsumo.simulationStep()
    return decisions, time.perf_counter() - start, libsumo.vehicle.getIDCount()


def _wrapped(backend, seed: int, actions: list) -> tuple[int, float, int]:
    backend.reset(seed)
    start = time.perf_counter()
    n = 0
    for action in actions:
        n += 1
        result = backend.step(action)
        if result.done:
            break
    return n, time.perf_counter() - start, len(result.world.vehicles)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=4)
    parser.add_argument("--scenario", default="sumo-highway")
    args = parser.parse_args()
    scenario = load_scenario(args.scenario)
    config = scenario.sumo
    backend = make_backend(scenario)
    rng = np.random.default_rng(0)
    totals = {"raw": [0, 0.0], "drive-il": [0, 0.0]}
    vehicles = []
    for k in range(args.episodes):
        seed = scenario.seeds.eval.start + k
        actions = [MetaAction(int(a)) for a in rng.choice([1, 1, 1, 3, 4], size=config.decisions_per_episode)]
        for side in ("raw", "drive-il") if k % 2 == 0 else ("drive-il", "raw"):
            if side == "raw":
                n, dt, count = _raw(backend, seed, config.decisions_per_episode, config.steps_per_decision)
            else:
                n, dt, count = _wrapped(backend, seed, actions)
            totals[side][0] += n
            totals[side][1] += dt
            vehicles.append(count)
    backend.close()
    raw = totals["raw"][0] / totals["raw"][1]
    wrapped = totals["drive-il"][0] / totals["drive-il"][1]
    print(
        f"{args.scenario}: {config.steps_per_decision} SUMO steps per decision, {np.mean(vehicles):.0f} vehicles"
    )
    print(f"{'side':<10} {'decisions/s':>12} {'SUMO steps/s':>13}")
    for name, rate in (("raw", raw), ("drive-il", wrapped)):
        print(f"{name:<10} {rate:>12.1f} {rate * config.steps_per_decision:>13.1f}")
    print(f"ratio drive-il/raw {wrapped / raw:.2f}, overhead {raw / wrapped - 1:.1%}")


if __name__ == "__main__":
    main()
