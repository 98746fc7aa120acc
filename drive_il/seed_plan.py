"""Which seeds a job drives, and the check, before it starts, that they fit the scenario's sealed ranges.

A job's parts each drive seeds from one named range (:class:`~drive_il.config_seeds.Seeds`):
demonstrations, held-out states and DAgger roll-outs from ``train``, tuning roll-outs from
``validation``, evaluations from ``eval``. A part that ran past its range used to take seeds
of the next one silently (roll-outs on evaluation worlds, or on the demonstrations' own
seeds), so every job lays its parts out here, with pure functions, and refuses to start with
one ``FILE: seeds.RANGE: ...`` line per range that does not hold them.

Layout of the train range, unchanged from the first job: the demonstrations (and the
held-out few) take its first seeds, the DAgger and exp-weights roll-outs its last ones.
"""

from __future__ import annotations

import itertools
from collections.abc import Collection, Sequence
from dataclasses import dataclass

from drive_il.config import DAggerConfig, Seeds
from drive_il.errors import ConfigError, Problem

HOLDOUT_EPISODES = 4
"""Expert demonstrations never trained on: the states on which the realizability gap is measured."""


@dataclass(frozen=True)
class SeedUse:
    """The seeds one part of a job drives, the range they must come from, and what sized them."""

    purpose: str
    """What the seeds are for, as a message names it: ``demonstrations``, ``DAgger roll-outs``."""
    range: str
    """The field of :class:`Seeds` they belong to: ``train``, ``eval`` or ``validation``."""
    seeds: Sequence[int]
    sized_by: str
    """The settings that decide how many, so that a refusal says what to change."""


def first(seeds: Seeds, name: str, n: int, purpose: str, sized_by: str, *, skip: int = 0) -> SeedUse:
    """The ``n`` seeds after the first ``skip`` of range ``name`` (none when the scenario lacks it)."""
    r = seeds.ranges().get(name)
    start = (r.start if r is not None else 0) + skip  # a missing range: nominal seeds, refused by the check
    return SeedUse(purpose, name, range(start, start + n), sized_by)


def dagger_rollouts(seeds: Seeds, dagger: DAggerConfig) -> SeedUse:
    """Every round's roll-out seeds, round 1's first: the last ``rounds x episodes_per_round`` train seeds."""
    n = dagger.rounds * dagger.episodes_per_round
    return SeedUse(
        "DAgger roll-outs",
        "train",
        range(seeds.train.stop - n, seeds.train.stop),
        "dagger.rounds x dagger.episodes_per_round",
    )


def round_seeds(rollouts: SeedUse, round_index: int, per_round: int) -> list[int]:
    """The seeds round ``round_index`` (1-based) drives out of :func:`dagger_rollouts`."""
    return list(rollouts.seeds[(round_index - 1) * per_round : round_index * per_round])


def demonstrations(seeds: Collection[int], *, sized_by: str = "the demonstration logs") -> SeedUse:
    """Demonstrations a job was handed (read from their logs): they must be training seeds too."""
    return SeedUse("demonstrations", "train", sorted(set(int(s) for s in seeds)), sized_by)


def main_job_plan(
    seeds: Seeds, dagger: DAggerConfig, *, holdout: int = HOLDOUT_EPISODES
) -> tuple[SeedUse, ...]:
    """``drive-il run``: demonstrations for BC at every DAgger budget, the held-out few, roll-outs, evaluation."""
    budget = dagger.demo_episodes + dagger.rounds * dagger.episodes_per_round
    return (
        first(seeds, "train", budget, "demonstrations",
              "dagger.demo_episodes + dagger.rounds x dagger.episodes_per_round"),
        first(seeds, "train", holdout, "held-out demonstrations", f"{holdout} fixed", skip=budget),
        dagger_rollouts(seeds, dagger),
        first(seeds, "eval", dagger.final_episodes, "evaluations", "dagger.final_eval_episodes or eval_episodes"),
    )  # fmt: skip


def plan_problems(uses: Sequence[SeedUse], seeds: Seeds, *, source: str) -> list[Problem]:
    """One problem per range that does not hold its parts' seeds; none when the plan fits."""
    problems = []
    ranges = seeds.ranges()
    for name, group in itertools.groupby(sorted(uses, key=lambda u: u.range), key=lambda u: u.range):
        group = [u for u in group if len(u.seeds)]
        needed = sum(len(u.seeds) for u in group)
        parts = ", ".join(f"{len(u.seeds)} {u.purpose} ({u.sized_by})" for u in group)
        r = ranges.get(name)
        if r is None:
            if group:
                problems.append(Problem(source, f"seeds.{name}", f"missing; the job needs {needed}: {parts}"))
            continue
        if needed > r.count:
            problems.append(
                Problem(
                    source, f"seeds.{name}", f"{r} holds {r.count} seeds, the job needs {needed}: {parts}"
                )
            )
            continue
        problems += [
            Problem(
                source,
                f"seeds.{name}",
                f"{u.purpose} ({u.sized_by}) use seeds {min(u.seeds)} to {max(u.seeds)}, outside {name} {r}",
            )
            for u in group
            if min(u.seeds) < r.start or max(u.seeds) >= r.stop
        ]
        for a, b in itertools.combinations(group, 2):
            shared = sorted(set(a.seeds) & set(b.seeds))
            if shared:
                problems.append(
                    Problem(
                        source,
                        f"seeds.{name}",
                        f"{a.purpose} ({a.sized_by}) and {b.purpose} ({b.sized_by}) share "
                        f"{len(shared)} seed(s), the first {shared[0]}",
                    )
                )
    return problems


def check_plan(uses: Sequence[SeedUse], seeds: Seeds, *, source: str) -> None:
    """Refuse, before anything runs, a job whose seeds do not fit their ranges (see :func:`plan_problems`)."""
    problems = plan_problems(uses, seeds, source=source)
    if problems:
        raise ConfigError(problems)
