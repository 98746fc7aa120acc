"""The progress line a long phase prints where no progress bar shows (a log file)."""

from __future__ import annotations

from drive_il.rollout.heartbeat import Heartbeat


def test_a_line_at_most_every_interval_and_none_at_the_end():
    now = [0.0]
    said: list[str] = []
    beat = Heartbeat(said.append, "demonstrations", 5, every_s=30.0, clock=lambda: now[0])
    for t in (10.0, 31.0, 40.0, 75.0, 200.0):
        now[0] = t
        beat()
    assert said == [
        "demonstrations: 2/5 episodes, 31 s, 0.06 episodes/s, about 46 s to go",
        "demonstrations: 4/5 episodes, 75 s, 0.05 episodes/s, about 19 s to go",
    ]
    assert beat.done == 5
