"""Settings ranked over several network seeds at once: retrain_seeds.py records, pooled and paired with the first.

One retraining moves a student's collision count on 300 episodes by more than most settings do (network
seeds 0-8 on the same data: 6 to 21 of 300), so one network per setting cannot rank settings. Each file is
what ``retrain_seeds.py --records`` wrote for one setting (another sensor's run, another feature map...),
driven on the same episode seeds. Each file's ``seed_K`` students are matched with the first file's
``seed_K``, and every (network seed, episode seed) pair goes into one exact McNemar test. Episodes are
paired by seed even across sensors: a world is drawn from the episode seed alone, and the sensor draws its
noise from its own stream. Ensembles (names with ``+``) are listed, not pooled.

    python benchmarks/pool_retrains.py logs/retrain-default.json logs/retrain-oracle.json
"""

from __future__ import annotations

import os
import sys

sys.path[:] = [  # benchmarks/logging.py would shadow the standard library's logging
    p for p in sys.path if os.path.abspath(p or os.curdir) != os.path.dirname(os.path.abspath(__file__))
]

import argparse
import json
import re
from pathlib import Path

from drive_il.evaluation.paired import compare_pooled


class Refused(Exception):
    """A records file this cannot pool: one line, exit 2."""


NETWORK = re.compile(r"(?:^|/)seed_(\d+)$")


def networks(
    path: Path,
) -> tuple[dict[int, dict[int, bool]], dict[int, float], dict[str, tuple[int, int, float]]]:
    """Per network seed, its per-episode collisions and mean speed [m/s]; ensembles as (crashes, n, speed)."""
    try:
        document = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise Refused(f"{path}: not a retrain_seeds.py --records file ({exc})") from None
    try:
        return _networks(document, path)
    except (AttributeError, KeyError, TypeError, ValueError) as exc:
        raise Refused(
            f"{path}: not a retrain_seeds.py --records file ({type(exc).__name__}: {exc})"
        ) from None


def _networks(document, path: Path):
    collided, speed, ensembles, names = {}, {}, {}, {}
    for name, record in document.items():
        flags = {int(seed): bool(c) for seed, c in record["collided"].items()}
        if "+" in name:
            ensembles[name] = (sum(flags.values()), len(flags), record["mean_speed_mps"])
        elif match := NETWORK.search(name):
            k = int(match.group(1))
            if k in names:  # retrain_seeds.py --baseline writes the baseline's networks into the same file
                raise Refused(
                    f"{path}: two networks of seed {k} ({names[k]}, {name}): one retraining per file"
                )
            collided[k], speed[k], names[k] = flags, record["mean_speed_mps"], name
    return collided, speed, ensembles


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "records", type=Path, nargs="+", help="retrain_seeds.py --records files; the first is the baseline"
    )
    args = ap.parse_args()
    try:
        return pool(args.records)
    except Refused as exc:
        print(exc, file=sys.stderr)
        return 2


def pool(records: list[Path]) -> int:
    base, _, _ = networks(records[0])
    for path in records:
        collided, speed, ensembles = networks(path)
        shared = sorted(set(collided) & set(base))
        if not shared:
            raise Refused(f"{path}: no network seed in common with {records[0]}")
        episodes = {k: sorted(set(collided[k]) & set(base[k])) for k in shared}
        if not any(episodes.values()):
            raise Refused(f"{path}: no episode seed in common with {records[0]}")
        mine = {k: {e: collided[k][e] for e in episodes[k]} for k in shared}
        c = compare_pooled("this", "baseline", mine, base)
        crashes = round(c.value_a * c.n)
        low, high = c.ci95_a
        per_seed = ", ".join(str(sum(mine[k].values())) for k in shared)
        line = (f"{path}: networks {','.join(map(str, shared))}: {per_seed} collisions; pooled {crashes}/{c.n} "
                f"[{100 * low:.1f}, {100 * high:.1f}], {sum(speed[k] for k in shared) / len(shared):.2f} m/s")  # fmt: skip
        if path != records[0]:
            line += f"; vs the first, n = {c.n}: only this {c.only_a}, only the first {c.only_b}, McNemar p = {c.p_value:.4f}"
        print(line)
        for name, (k, m, v) in ensembles.items():
            print(f"    ensemble {name}: {k}/{m} collisions, {v:.2f} m/s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
