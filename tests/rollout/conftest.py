"""Shared by the roll-out tests: whether two records describe the same episode."""

from __future__ import annotations

import numpy as np

from drive_il.evaluation.records import EpisodeRecord


def same_episode(a: EpisodeRecord, b: EpisodeRecord) -> bool:
    """Same seed, outcome and ego trajectory (timings aside)."""
    return all(
        np.array_equal(getattr(a, f), getattr(b, f))
        for f in ("time_s", "position_m", "speed_mps", "lane_index", "ttc_s", "reward")
    ) and (a.outcome, a.seed) == (b.outcome, b.seed)
