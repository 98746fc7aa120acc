"""Stopping a job that meets nothing but simulator errors: N error episodes in a row, in seed order.

One error episode is kept and the job goes on (a SUMO load that failed for one seed, an ego
that found no gap to enter). Many in a row mean the scenario itself is broken (a route file
naming an edge its network lacks), and a job that went on would spend hours recording
nothing; the driver stops it with one line after ``scenario.max_consecutive_errors``.
"In a row" is in the job's seed order, not in the order records come back from the workers,
so whether and where a job stops does not depend on the executor or on timing.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from drive_il.config import Scenario
from drive_il.errors import TooManyErrors
from drive_il.evaluation.records import EpisodeRecord, Outcome


def error_run(errors: Sequence[bool | None], index: int) -> range:
    """The run of known errors (``True``) in a row through ``index``; empty when ``index`` is no error.

    ``None`` marks an episode not driven yet: it breaks no run and extends none.
    """
    if errors[index] is not True:
        return range(index, index)
    low, high = index, index + 1
    while low > 0 and errors[low - 1] is True:
        low -= 1
    while high < len(errors) and errors[high] is True:
        high += 1
    return range(low, high)


class ErrorGuard:
    """Sees every record of one job as it arrives; raises :class:`TooManyErrors` at the limit."""

    def __init__(self, scenario: Scenario, seeds: Sequence[int]) -> None:
        self._name = scenario.source
        self._limit = scenario.max_consecutive_errors
        self._seeds = list(seeds)
        self._index = {seed: k for k, seed in enumerate(self._seeds)}
        self._errors: list[bool | None] = [None] * len(self._seeds)

    def __call__(self, record: EpisodeRecord) -> None:
        k = self._index.get(record.seed)
        if k is None:
            return
        self._errors[k] = record.outcome is Outcome.ERROR
        run = error_run(self._errors, k)
        if len(run) >= self._limit:
            first, last = self._seeds[run[0]], self._seeds[run[-1]]
            raise TooManyErrors(
                f"{self._name}: max_consecutive_errors: stopped after {len(run)} error episodes in a row "
                f"(seeds {first} to {last}); the last: {record.error}"
            )


def guarded(
    scenario: Scenario, seeds: Sequence[int], on_record: Callable[[EpisodeRecord], None] | None
) -> Callable[[EpisodeRecord], None]:
    """``on_record`` behind an :class:`ErrorGuard` for this job's seeds: what the runner hands its executor."""
    guard = ErrorGuard(scenario, seeds)

    def seen(record: EpisodeRecord) -> None:
        guard(record)
        if on_record is not None:
            on_record(record)

    return seen
