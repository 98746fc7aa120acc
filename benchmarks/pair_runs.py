"""Two runs' policies on the seeds both drove: collisions with Wilson intervals, speed, exact McNemar.

Reads two ``eval/<policy>.json`` files that ``drive-il run`` wrote (for example the final DAgger students of
two runs that differ in one setting and evaluated the same seeds), or two files of ``drive-il eval --json``
(any two policies, a student folder among them, on the same ``--seed`` and ``--episodes``), and pairs them
seed by seed.

    python benchmarks/pair_runs.py logs/a/eval/dagger_round_6.json logs/b/eval/dagger_round_6.json
    drive-il eval highway --policy logs/a/policy_6 --seed 200000 --episodes 600 --json logs/a.json
    drive-il eval highway --policy logs/b/policy_6 --seed 200000 --episodes 600 --json logs/b.json
    python benchmarks/pair_runs.py logs/a.json logs/b.json
"""

from __future__ import annotations

import os
import sys

sys.path[:] = [  # benchmarks/logging.py would shadow the standard library's logging
    p for p in sys.path if os.path.abspath(p or os.curdir) != os.path.dirname(os.path.abspath(__file__))
]

import argparse
import json
from pathlib import Path

from drive_il.evaluation.paired import compare_collisions


class Refused(Exception):
    """An input this cannot pair: one line, exit 2."""


def _load(path: Path) -> tuple[dict[int, bool], float]:
    """Per-seed collision flags and the summary's mean speed [m/s] of one evaluation file."""
    if path.is_dir():
        hint = f" (for example {path / 'eval' / 'dagger_round_6.json'})" if (path / "eval").is_dir() else ""
        raise Refused(f"{path}: a folder; give an evaluation file, eval/<policy>.json{hint}")
    try:
        document = json.loads(path.read_text())
        # drive-il run's files nest the summary; drive-il eval --json has its fields at the top, and the rows
        summary, rows = (document["summary"], document["episodes"]) if "summary" in document else (
            document, document["per_episode"])  # fmt: skip
        return {int(e["seed"]): bool(e["collided"]) for e in rows}, float(summary["mean_speed_mps"])
    except OSError as exc:
        raise Refused(f"{path}: cannot read it ({exc.strerror})") from None
    except (ValueError, KeyError, TypeError) as exc:
        raise Refused(
            f"{path}: not an evaluation file of drive-il run or drive-il eval --json ({type(exc).__name__}: {exc})"
        ) from None


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("a", type=Path)
    ap.add_argument("b", type=Path)
    args = ap.parse_args()
    try:
        (a, speed_a), (b, speed_b) = _load(args.a), _load(args.b)
    except Refused as exc:
        print(exc, file=sys.stderr)
        return 2
    c = compare_collisions(str(args.a), str(args.b), a, b)
    for name, rate, (low, high), speed in (
        (c.a, c.value_a, c.ci95_a, speed_a),
        (c.b, c.value_b, c.ci95_b, speed_b),
    ):
        print(
            f"{name}: {round(rate * c.n)}/{c.n} collisions [{100 * low:.1f}, {100 * high:.1f}], {speed:.2f} m/s"
        )
    print(f"n = {c.n}: only the first crashed on {c.only_a}, only the second on {c.only_b}, "
          f"exact McNemar p = {c.p_value:.3f}")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
