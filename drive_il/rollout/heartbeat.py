"""A progress line every so often while a long phase drives its episodes.

A terminal gets a progress bar from the CLI; a log file (nohup, CI) got nothing between a phase's
first line and its last, 400 s of silence in ``make demo``'s demonstrations. A :class:`Heartbeat`
is the ``on_episode`` callback that says how far a phase has got, at most once per ``every_s``.

It hears of an episode when its record reaches the driver: per episode in this process and for
evaluations on a pool (one seed a chunk), but only when a worker's whole chunk ends for a recording
on a pool (one part file a worker), so those phases stay quiet until then.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable

from drive_il.evaluation.records import EpisodeRecord

MIN_FOR_RATE = 5
"""Episodes seen before a line gives a rate and the time to go."""


class Heartbeat:
    """``on_episode`` for a phase of ``total`` episodes: done and total, elapsed, rate and ETA, every ``every_s``."""

    def __init__(self, on_event: Callable[[str], None], label: str, total: int, *, every_s: float = 30.0,
                 clock: Callable[[], float] = time.monotonic) -> None:  # fmt: skip
        self._say, self._label, self._total, self._every_s, self._clock = (
            on_event,
            label,
            total,
            every_s,
            clock,
        )
        self._start = self._last = clock()
        self.done = 0

    def __call__(self, record: EpisodeRecord | None = None) -> None:
        self.done += 1
        now = self._clock()
        if now - self._last >= self._every_s and self.done < self._total:
            self._last = now
            elapsed = now - self._start
            rate = self.done / max(elapsed, 1e-9)
            line = f"{self._label}: {self.done}/{self._total} episodes, {elapsed:.0f} s"
            if self.done >= MIN_FOR_RATE:  # one episode's arrival says nothing about the rate
                line += f", {rate:.2f} episodes/s, about {(self._total - self.done) / rate:.0f} s to go"
            self._say(line)


def to_stderr(line: str) -> None:
    """An ``on_event`` for a script whose stdout is its results: progress lines go to stderr."""
    print(line, file=sys.stderr, flush=True)
