"""How many decisions after a bad action its collision shows: what AggreVaTe's roll-out length must reach.

At every ``--every``-th state of expert-driven episodes (validation seeds by default), each
meta-action is taken on a clone and the expert drives on for up to ``--max-steps`` decisions;
for the roll-outs that end in a collision it prints after how many decisions (1 = the action's
own step) and which fraction a roll-out of N decisions would see. Also, at the same states, how
often the expert's own action is among the cheapest under the task cost with N = ``--max-steps``.

    PYTHONPATH=. python -m benchmarks.collision_delay highway --seeds 200000:200006 --every 3
"""

from __future__ import annotations

import argparse

import numpy as np

from drive_il.experts.factory import make_expert
from drive_il.learning.aggrevate import ACTIONS, cost_to_go
from drive_il.rollout.episode import run_episode
from drive_il.scenarios import load_scenario
from drive_il.sim.actions import MetaAction
from drive_il.sim.backend import EventKind
from drive_il.sim.factory import make_backend


def collision_step(backend, first: MetaAction, expert, *, max_steps: int) -> int:
    """Decisions until ``first``-then-expert collides on a clone of ``backend`` (0: no collision within max_steps)."""
    twin, action = backend.clone(), first
    for k in range(1, max_steps + 1):
        result = twin.step(action)
        if any(e.kind is EventKind.COLLISION for e in result.events):
            return k
        if result.done:
            return 0
        action = expert.act(result.world)
    return 0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario")
    parser.add_argument("--seeds", default="200000:200006", help="START:STOP (validation seeds)")
    parser.add_argument("--every", type=int, default=3, help="probe every k-th decision")
    parser.add_argument("--max-steps", type=int, default=15, help="longest roll-out [decisions]")
    parser.add_argument(
        "--short", type=int, default=6, help="AggreVaTe's roll-out length, compared with the longest"
    )
    args = parser.parse_args()
    scenario = load_scenario(args.scenario)
    expert = make_expert(scenario)
    start, stop = (int(x) for x in args.seeds.split(":"))
    delays, states, expert_cheapest, costs_all = [], 0, 0, []
    short_cheapest, same_choice, repeat_gap = 0, 0, 0.0

    def probe(backend) -> None:
        nonlocal states, expert_cheapest, short_cheapest, same_choice, repeat_gap
        world = backend.world()
        if (
            world.step % args.every
            or world.vehicles.crashed[0]
            or world.step >= scenario.timing.decisions_per_episode
        ):
            return
        states += 1
        own = int(expert.act(world))
        for a in ACTIONS:
            k = collision_step(backend, a, expert, max_steps=args.max_steps)
            if k:
                delays.append(k)
        costs, _ = cost_to_go(backend, expert, scenario, steps=args.max_steps)
        costs_all.append(costs)
        expert_cheapest += int(costs[own] <= costs.min() + 1e-12)
        short, _ = cost_to_go(backend, expert, scenario, steps=args.short)
        again, _ = cost_to_go(backend, expert, scenario, steps=args.short)
        repeat_gap = max(repeat_gap, float(np.abs(short - again).max()))
        short_cheapest += int(short[own] <= short.min() + 1e-12)
        same_choice += int(costs[int(np.argmin(short))] <= costs.min() + 1e-12)

    with make_backend(scenario) as backend:
        for seed in range(start, stop):
            run_episode(backend, scenario, make_expert(scenario), seed, on_state=probe)
    d = np.asarray(delays)
    print(
        f"{states} states, {len(d)} of {5 * states} first actions collide within {args.max_steps} decisions"
    )
    if len(d):
        print("delay [decisions] counts:", {int(k): int((d == k).sum()) for k in np.unique(d)})
        for n in (2, 4, 6, 8, 10, 12, 15):
            print(f"  N={n:2d} sees {np.mean(d <= n):.1%} of them")
    c = np.asarray(costs_all)
    spread = c.max(axis=1) - c.min(axis=1)
    print(f"expert's own action the cheapest (N={args.max_steps}): {expert_cheapest}/{states}")
    print(f"states where the 5 costs differ by > 0.01: {(spread > 0.01).sum()}/{states}")
    print(f"expert's own action the cheapest (N={args.short}): {short_cheapest}/{states}")
    print(f"N={args.short}'s cheapest action also the cheapest at N={args.max_steps}: {same_choice}/{states}")
    print(
        f"largest difference between two roll-outs of the same state and action (N={args.short}): {repeat_gap:.3g}"
    )


if __name__ == "__main__":
    main()
