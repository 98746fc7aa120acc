"""Pure statistics for run reports: percentile bootstrap intervals and safe ratios.

Evaluation runs have tens of episodes, and several report metrics (collision
rate near 0, the median of per-episode minimum TTC) are far from normal, so
intervals come from resampling episodes rather than from a normal formula.
Every function takes its random generator explicitly, so a report computed
twice from the same run folder is byte-identical.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence

import numpy as np

Statistic = Callable[..., float]

# Report metric -> (per-episode field of an eval JSON, statistic the summary uses for it).
# min_ttc_s is a median in Summary, so its interval is a median's interval too.
EPISODE_METRICS: dict[str, tuple[str, Statistic]] = {
    "collision_rate": ("collided", np.mean),
    "mean_speed_mps": ("mean_speed_mps", np.mean),
    "progress_m": ("progress_m", np.mean),
    "mean_return": ("return", np.mean),
    "min_ttc_s": ("min_ttc_s", np.median),
}


def _resampled(statistic: Statistic, samples: np.ndarray) -> np.ndarray:
    """``statistic`` of each row; vectorised when it accepts ``axis`` (numpy reductions do)."""
    try:
        out = np.asarray(statistic(samples, axis=1), dtype=np.float64)
        if out.shape == (samples.shape[0],):
            return out
    except TypeError:
        pass
    return np.array([statistic(row) for row in samples], dtype=np.float64)


def bootstrap_ci(
    values: np.ndarray,
    statistic: Statistic = np.mean,
    *,
    rng: np.random.Generator,
    resamples: int = 2000,
    level: float = 0.95,
) -> tuple[float, float]:
    """Percentile bootstrap interval of ``statistic`` over ``values``.

    Non-finite values are dropped first (an episode without a measurable value
    says nothing about the statistic); with nothing left the interval is
    ``(nan, nan)`` so callers can print '-' instead of special-casing.
    """
    if resamples < 1:
        raise ValueError(f"resamples must be >= 1, got {resamples}")
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must be in (0, 1), got {level}")
    x = np.asarray(values, dtype=np.float64).ravel()
    x = x[np.isfinite(x)]
    if x.size == 0:
        return (math.nan, math.nan)
    stats = _resampled(statistic, x[rng.integers(0, x.size, size=(resamples, x.size))])
    tail = 100.0 * (1.0 - level) / 2.0
    lo, hi = np.percentile(stats, [tail, 100.0 - tail])
    return (float(lo), float(hi))


def episode_values(episodes: Sequence[Mapping], field: str) -> np.ndarray:
    """One float per episode for ``field`` (booleans become 0/1, null becomes NaN)."""
    return np.array([math.nan if e.get(field) is None else float(e[field]) for e in episodes], np.float64)


def episode_ci95(
    episodes: Sequence[Mapping], *, rng: np.random.Generator, resamples: int = 2000
) -> dict[str, tuple[float, float]]:
    """95% bootstrap interval of every :data:`EPISODE_METRICS` metric, resampling episodes.

    Metrics are resampled one after another from the same ``rng``, so the
    result depends only on the episodes and the generator's seed.
    """
    return {
        metric: bootstrap_ci(episode_values(episodes, field), stat, rng=rng, resamples=resamples)
        for metric, (field, stat) in EPISODE_METRICS.items()
    }


def safe_ratio(numerator: float | None, denominator: float | None) -> float:
    """``numerator / denominator``, NaN when either is missing or the denominator is 0 or non-finite."""
    if numerator is None or denominator is None:
        return math.nan
    if not (math.isfinite(numerator) and math.isfinite(denominator)) or denominator == 0:
        return math.nan
    return numerator / denominator


def intervals_overlap(a: Sequence[float], b: Sequence[float]) -> bool | None:
    """Whether two ``(lo, hi)`` intervals share a point; None when either is undefined."""
    if not all(v is not None and math.isfinite(v) for v in (*a, *b)):
        return None
    return a[0] <= b[1] and b[0] <= a[1]


def nan_to_none(value):
    """NaN/inf become None throughout nested dicts/lists, so ``json.dumps(allow_nan=False)`` accepts them."""
    if isinstance(value, dict):
        return {k: nan_to_none(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [nan_to_none(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
