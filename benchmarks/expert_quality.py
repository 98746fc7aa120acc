"""How good is the expert? It and reference policies on the same evaluation seeds, against the quality bar.

Every policy drives the same evaluation seeds of each scenario in one run, so
the rows of a table differ only by who drives:

- ``expert``: the privileged planner under test (sees the World, not the simulator);
- ``autopilot``: highway-env's own IDM/MOBIL driving the ego, i.e. how the
  surrounding traffic itself would do in its seat;
- ``lookahead``: a brute-force search on clones of the simulator, a perfect
  model the expert may not use; it shows what a short-horizon search can reach
  and what it costs per decision. It is slow, so it drives only the first
  ``--lookahead-episodes`` of the same seeds, and it has no continuous version.

A policy a scenario cannot run (lookahead on a continuous scenario, a name not
registered) is reported as skipped. After the tables come the quality bars
(:data:`BARS`), one PASS/FAIL line each (SKIP where the expert did not run,
INFO where a number is reported only); the exit status is 1 if any bar fails.

    python benchmarks/expert_quality.py --episodes 20
    python benchmarks/expert_quality.py --scenarios highway --policies expert,autopilot --json logs/q.json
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
import json
import math
import operator
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from drive_il.config import Scenario
from drive_il.config_seeds import SeedRange
from drive_il.errors import ConfigError, DriveILError, PolicyError, Problem
from drive_il.evaluation.metrics import Summary, summarize
from drive_il.policies.registry import policy_factory
from drive_il.rollout.executors import Executor, ExecutorKind, open_executor
from drive_il.rollout.runner import run_episodes
from drive_il.scenarios import load_scenario

EVERY_SCENARIO = "*"


@dataclass(frozen=True)
class Bar:
    """One requirement on the expert's summary in one scenario (or in every scenario).

    ``op`` None means the number is reported only. With ``relative_to`` the
    threshold is an offset from that policy's value in the same scenario, or
    ``when_zero`` where that value is 0 (no collisions of the autopilot to match).
    """

    scenario: str
    metric: str
    op: str | None
    threshold: float = math.nan
    relative_to: str | None = None
    when_zero: float | None = None


BARS: list[Bar] = [
    Bar("highway", "collision_rate", "<=", 0.01),
    Bar("highway", "mean_speed_mps", ">=", 25.0),
    Bar("highway-dense", "collision_rate", "<=", 0.01),
    Bar("highway-dense", "mean_speed_mps", ">=", 3.0, relative_to="autopilot"),
    Bar("merge", "collision_rate", "<=", 0.02),
    # issue 14: the paths-frame expert crashes no more often than highway-env's autopilot (at most 2% where
    # the autopilot never does) and gets at least as far
    Bar("roundabout", "collision_rate", "<=", 0.0, relative_to="autopilot", when_zero=0.02),
    Bar("roundabout", "progress_m", ">=", 0.0, relative_to="autopilot"),
    Bar("roundabout", "mean_speed_mps", None),
    Bar("intersection", "collision_rate", "<=", 0.0, relative_to="autopilot", when_zero=0.02),
    Bar("intersection", "progress_m", ">=", 0.0, relative_to="autopilot"),
    Bar("intersection", "mean_speed_mps", None),
    Bar("highway-continuous", "collision_rate", "<=", 0.02),
    Bar("highway-continuous", "mean_speed_mps", ">=", 24.0),
    # Issue 14: routes that need a lane. Collisions at most the autopilot's (2% where it has none),
    # progress along the route at least its own; the exit-taken rate is reported for every policy.
    *(
        bar
        for name in ("exit", "onramp", "sumo-onramp", "sumo-intersection")
        for bar in (
            Bar(name, "collision_rate", "<=", 0.0, relative_to="autopilot", when_zero=0.02),
            Bar(name, "progress_m", ">=", 0.0, relative_to="autopilot"),
        )
    ),
    Bar("exit", "destination_rate", None),
    Bar(EVERY_SCENARIO, "decision_ms_p95", "<=", 500.0),
]
"""The expert's quality bar; every check reads the point estimate of the expert's :class:`Summary`."""

SUBJECT = "expert"
_OPS: dict[str, Callable[[float, float], bool]] = {"<=": operator.le, ">=": operator.ge}


def _num(value: float, digits: int = 2) -> str:
    return "-" if not math.isfinite(value) else f"{value:.{digits}f}"


def _collisions(s: Summary) -> str:
    low, high = s.collision_rate_ci95
    count = round(s.collision_rate * s.episodes)
    return f"{count}/{s.episodes} {100 * s.collision_rate:.1f}% [{100 * low:.1f}, {100 * high:.1f}]"


def _destination(s: Summary) -> str:
    if not math.isfinite(s.destination_rate):
        return "-"
    low, high = s.destination_rate_ci95
    return f"{100 * s.destination_rate:.1f}% [{100 * low:.1f}, {100 * high:.1f}]"


def _limit(metric: str, value: float) -> str:
    return f"{100 * value:g}%" if metric in ("collision_rate", "destination_rate") else f"{value:.4g}"


def _metric(s: Summary, metric: str) -> str:
    if metric == "collision_rate":
        return _collisions(s)
    if metric == "destination_rate":
        return _destination(s)
    unit = "m/s" if metric.endswith("mps") else "m" if metric.endswith("_m") else "ms"
    return f"{_num(getattr(s, metric))} {unit}"


_COLUMNS = (
    ("policy", 12), ("episodes", 8), ("collisions (95% CI)", 28), ("speed [m/s]", 14),
    ("progress [m]", 12), ("destination (95% CI)", 22), ("decide mean [ms]", 16), ("decide p95 [ms]", 15),
)  # fmt: skip


def _line(cells: tuple[str, ...]) -> str:
    """The first column left-aligned, the numbers right-aligned."""
    return "  ".join(
        c.ljust(w) if i == 0 else c.rjust(w)
        for i, (c, (_, w)) in enumerate(zip(cells, _COLUMNS, strict=True))
    )


def print_table(name: str, rows: list[Summary], skipped: dict[str, str]) -> None:
    print(f"\n{name}")
    print(_line(tuple(h for h, _ in _COLUMNS)))
    for s in rows:
        print(
            _line(
                (
                    s.policy,
                    str(s.episodes),
                    _collisions(s),
                    f"{_num(s.mean_speed_mps)} ± {_num(s.mean_speed_ci95_mps)}",
                    _num(s.progress_m, 1),
                    _destination(s),
                    _num(s.decision_ms_mean, 1),
                    _num(s.decision_ms_p95, 1),
                )
            )
        )
    for policy, reason in skipped.items():
        print(f"{policy.ljust(_COLUMNS[0][1])}  skipped: {reason}")
    for s in rows:
        if s.error_rate > 0:
            print(f"warning: {s.policy}: {100 * s.error_rate:.1f}% of episodes ended in a simulator error")


def check_bar(bar: Bar, scenario: str, by_policy: dict[str, Summary], skipped: dict[str, str]) -> dict:
    """The bar's verdict in ``scenario``: PASS, FAIL, INFO (reported only) or SKIP (a policy did not run)."""
    what = f"{scenario}: {SUBJECT} {bar.metric}"
    missing = [p for p in (SUBJECT, bar.relative_to) if p is not None and p not in by_policy]
    if missing:
        reasons = "; ".join(f"{p} skipped ({skipped.get(p, 'not in --policies')})" for p in missing)
        return {"bar": what, "verdict": "SKIP", "detail": reasons}
    subject = by_policy[SUBJECT]
    measured = getattr(subject, bar.metric)
    detail = _metric(subject, bar.metric)
    if bar.op is None:
        return {"bar": what, "verdict": "INFO", "measured": measured, "detail": detail}
    threshold = bar.threshold
    if bar.relative_to is not None:
        base = getattr(by_policy[bar.relative_to], bar.metric)
        if bar.when_zero is not None and base == 0:
            threshold = bar.when_zero
            detail += f" vs {bar.relative_to} {_num(base)}, which has none"
        else:
            threshold += base
            detail += f" vs {bar.relative_to} {_num(base)} {bar.threshold:+g}"
    ok = math.isfinite(measured) and _OPS[bar.op](measured, threshold)
    return {
        "bar": what,
        "verdict": "PASS" if ok else "FAIL",
        "measured": measured,
        "threshold": threshold,
        "detail": f"{detail} (need {bar.op} {_limit(bar.metric, threshold)})",
    }


def seed_range(scenario: Scenario, name: str) -> SeedRange:
    """The scenario's ``eval`` or ``validation`` range (an error where it has no validation range)."""
    chosen = scenario.seeds.eval if name == "eval" else scenario.seeds.validation
    if chosen is None:
        raise ConfigError(
            [Problem(scenario.name, "seeds.validation", "this scenario has no validation range")]
        )
    return chosen


def drawn_seeds(scenario: Scenario, name: str, *, episodes: int, offset: int = 0) -> list[int]:
    """``episodes`` seeds of the scenario's ``name`` range after skipping its first ``offset``.

    A final measurement on seeds nobody has looked at yet: the first ``offset`` were drawn before.
    """
    if offset < 0:
        raise ConfigError([Problem(scenario.name, "--seed-offset", f"must be >= 0, got {offset}")])
    return list(seed_range(scenario, name).seeds(offset + episodes))[offset:]


def evaluate(
    scenario: Scenario, policies: list[str], args: argparse.Namespace, pool: Executor
) -> tuple[list[Summary], dict[str, str]]:
    """Summaries of every policy that can drive ``scenario``, and why the others were skipped."""
    seeds = drawn_seeds(scenario, args.seed_range, episodes=args.episodes, offset=args.seed_offset)
    rows, skipped = [], {}
    for name in policies:
        try:
            factory = policy_factory(name)
            factory(scenario)
        except PolicyError as exc:
            skipped[name] = str(exc)
            continue
        run_seeds = seeds[: args.lookahead_episodes] if name == "lookahead" else seeds
        start = time.perf_counter()
        records = run_episodes(scenario, factory, run_seeds, executor=pool)
        print(
            f"  {scenario.name}: {name} drove {len(records)} episodes in {time.perf_counter() - start:.1f} s",
            file=sys.stderr,
        )
        rows.append(summarize(records))
    return rows, skipped


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--scenarios", default="highway,highway-dense,merge,roundabout,highway-continuous,exit,onramp"
    )
    parser.add_argument("--policies", default="expert,autopilot,lookahead")
    parser.add_argument("--episodes", type=int, default=100, help="evaluation seeds per scenario")
    parser.add_argument(
        "--seed-range",
        choices=("eval", "validation"),
        default="eval",
        help="which of the scenario's seed ranges to drive: validation for tuning, eval once at the end",
    )
    parser.add_argument(
        "--seed-offset",
        type=int,
        default=0,
        metavar="K",
        help="skip the first K seeds of the range (a fresh draw of seeds not looked at before)",
    )
    parser.add_argument("--workers", type=int, default=2, help="processes (one pool for the whole run)")
    parser.add_argument(
        "--lookahead-episodes", type=int, default=20, help="lookahead drives only the first K of the seeds"
    )
    parser.add_argument("--json", type=Path, metavar="OUT", help="write every summary and verdict here")
    args = parser.parse_args()
    policies = args.policies.split(",")
    try:
        scenarios = [load_scenario(name) for name in args.scenarios.split(",")]  # fail before any driving
        for scenario in scenarios:
            drawn_seeds(scenario, args.seed_range, episodes=args.episodes, offset=args.seed_offset)
    except DriveILError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2

    results = []
    with open_executor(ExecutorKind.POOL, workers=args.workers) as pool:
        for scenario in scenarios:
            rows, skipped = evaluate(scenario, policies, args, pool)
            print_table(scenario.name, rows, skipped)
            results.append((scenario.name, rows, skipped))

    print("\nquality bar")
    verdicts = []
    for name, rows, skipped in results:
        by_policy = {s.policy: s for s in rows}
        for bar in BARS:
            if bar.scenario in (name, EVERY_SCENARIO):
                verdict = check_bar(bar, name, by_policy, skipped)
                print(f"  {verdict['verdict']:<4}  {verdict['bar']}: {verdict['detail']}")
                verdicts.append(verdict)

    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        document = {
            "episodes": args.episodes,
            "seed_range": args.seed_range,
            "seed_offset": args.seed_offset,
            "lookahead_episodes": args.lookahead_episodes,
            "summaries": [s.to_json() for _, rows, _ in results for s in rows],
            "skipped": [
                {"scenario": n, "policy": p, "reason": r} for n, _, sk in results for p, r in sk.items()
            ],
            "bars": [
                {
                    k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                    for k, v in verdict.items()
                }
                for verdict in verdicts
            ],
        }
        args.json.write_text(json.dumps(document, indent=2) + "\n", encoding="utf-8")
    return 1 if any(v["verdict"] == "FAIL" for v in verdicts) else 0


if __name__ == "__main__":
    sys.exit(main())
