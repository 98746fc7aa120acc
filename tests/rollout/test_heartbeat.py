"""The progress line a long phase prints where no progress bar shows (a log file)."""

from __future__ import annotations

from drive_il.rollout.heartbeat import Heartbeat


def _beats(total: int, times: list[float]) -> list[str]:
    now = [0.0]
    said: list[str] = []
    beat = Heartbeat(said.append, "demonstrations", total, every_s=30.0, clock=lambda: now[0])
    for t in times:
        now[0] = t
        beat()
    return said


def test_a_line_at_most_every_interval_and_none_at_the_end():
    assert _beats(5, [10.0, 31.0, 40.0, 75.0, 200.0]) == [
        "demonstrations: 2/5 episodes, 31 s",
        "demonstrations: 4/5 episodes, 75 s",
    ]


def test_rate_and_time_to_go_once_enough_episodes_came_in():
    said = _beats(20, [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 40.0])
    assert said == ["demonstrations: 10/20 episodes, 40 s, 0.25 episodes/s, about 40 s to go"]


def test_no_rate_from_a_single_episode():
    assert _beats(500, [255.0]) == ["demonstrations: 1/500 episodes, 255 s"]
