"""Several policies on the same seeds, each paired with the first: what the tuning benchmarks print.

A benchmark that compares settings (veto thresholds, retrained networks, ensembles) drives each on the
same seeds and reports, per policy, its collisions with a Wilson interval and its mean speed, and for
every policy after the first the exact McNemar test against the first on the seeds only one of them
crashed on. Validation seeds for anything tuned on.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

from drive_il.config import Scenario
from drive_il.evaluation.metrics import summarize, wilson_interval
from drive_il.evaluation.paired import Comparison, compare_collisions
from drive_il.evaluation.records import completed
from drive_il.rollout.executors import Executor
from drive_il.rollout.heartbeat import Heartbeat
from drive_il.rollout.runner import run_episodes


@dataclass(frozen=True)
class Driven:
    """One policy's episodes on the shared seeds, and its test against the first policy (None for the first)."""

    name: str
    collided: dict[int, bool]
    """Per seed of the episodes driven to an end: whether it collided."""
    mean_speed_mps: float
    against_first: Comparison | None

    @property
    def line(self) -> str:
        crashes, n = sum(self.collided.values()), len(self.collided)
        low, high = wilson_interval(crashes, n)
        text = f"{self.name}: {crashes}/{n} collisions [{100 * low:.1f}, {100 * high:.1f}], {self.mean_speed_mps:.2f} m/s"
        c = self.against_first
        if c is not None:
            text += f"; vs the first: only this {c.only_a}, only the first {c.only_b}, McNemar p = {c.p_value:.3f}"
        return text


def side_by_side(
    scenario: Scenario,
    policies: Sequence[tuple[str, Callable]],
    seeds: Sequence[int],
    *,
    executor: Executor,
    on_event: Callable[[str], None] | None = None,
    every_s: float = 30.0,
) -> Iterator[Driven]:
    """Drive each ``(name, picklable policy factory)`` on ``seeds`` in turn; yield each as it finishes.

    ``on_event``: hears a progress line (a :class:`~drive_il.rollout.heartbeat.Heartbeat`) at most every
    ``every_s`` while a policy drives: a tuning benchmark runs for minutes per policy, and its result lines
    come only when each policy is done.
    """
    first: dict[int, bool] | None = None
    for name, factory in policies:
        beat = (
            Heartbeat(on_event, name.strip(), len(seeds), every_s=every_s) if on_event is not None else None
        )
        records = completed(run_episodes(scenario, factory, seeds, executor=executor, on_episode=beat))
        collided = {r.seed: bool(r.collided) for r in records}
        against = None if first is None else compare_collisions(name, "first", collided, first)
        first = collided if first is None else first
        yield Driven(name, collided, summarize(records).mean_speed_mps, against)
