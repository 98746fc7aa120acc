"""Paired comparisons of two policies driven on the same evaluation seeds, and count intervals.

Two policies evaluated on the same seeds met the same traffic, so the right comparison is
per seed: the exact McNemar test on the seeds where only one of them collided, and a paired
bootstrap (resampling seeds, keeping each seed's pair together) for per-episode means such as
speed and progress. Comparing two unpaired intervals throws that pairing away: two 95%
intervals can overlap while the paired test is significant, and a report that says both
contradicts itself. Every function takes its random generator explicitly, so a report
computed twice is byte-identical.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from drive_il.evaluation.metrics import paired_collisions, wilson_interval

MCNEMAR = "exact McNemar"
PAIRED_BOOTSTRAP = "paired bootstrap"


@dataclass(frozen=True)
class PairedDifference:
    """A paired bootstrap of ``mean(a - b)`` over the seeds both policies drove.

    Attributes:
        n: pairs (shared seeds with a finite value for both).
        mean_a, mean_b: the two means over those pairs [the metric's unit].
        difference: ``mean_a - mean_b``.
        ci95: 95% percentile interval of the resampled difference.
        p_value: two-sided bootstrap p, ``min(1, 2 min(P*(d <= 0), P*(d >= 0)))`` with the usual
            ``(k + 1) / (B + 1)`` correction, so it is never 0; NaN without pairs.
    """

    n: int
    mean_a: float
    mean_b: float
    difference: float
    ci95: tuple[float, float]
    p_value: float


def paired_bootstrap(
    a: np.ndarray, b: np.ndarray, *, rng: np.random.Generator, resamples: int = 2000
) -> PairedDifference:
    """Paired bootstrap of the mean difference of ``(n,)`` arrays ``a`` and ``b`` (row i: one seed).

    Pairs with a non-finite side are dropped first (an error episode has no speed).
    """
    if resamples < 1:
        raise ValueError(f"resamples must be >= 1, got {resamples}")
    a, b = np.asarray(a, np.float64).ravel(), np.asarray(b, np.float64).ravel()
    if a.shape != b.shape:
        raise ValueError(f"paired arrays differ in length: {a.size} and {b.size}")
    keep = np.isfinite(a) & np.isfinite(b)
    a, b = a[keep], b[keep]
    if a.size == 0:
        return PairedDifference(0, math.nan, math.nan, math.nan, (math.nan, math.nan), math.nan)
    d = a - b
    stats = d[rng.integers(0, d.size, size=(resamples, d.size))].mean(axis=1)
    lo, hi = np.percentile(stats, [2.5, 97.5])
    tail = min(int((stats <= 0).sum()), int((stats >= 0).sum()))
    p = min(1.0, 2.0 * (tail + 1) / (resamples + 1))
    return PairedDifference(int(d.size), float(a.mean()), float(b.mean()), float(d.mean()),
                            (float(lo), float(hi)), p)  # fmt: skip


def _poisson_cdf(k: int, mu: float) -> float:
    """P(X <= k) for X ~ Poisson(mu), summed in log space (k is a takeover count: small)."""
    if mu <= 0:
        return 1.0
    terms = [j * math.log(mu) - mu - math.lgamma(j + 1) for j in range(k + 1)]
    top = max(terms)
    return min(1.0, math.exp(top) * sum(math.exp(t - top) for t in terms))


def _solve(f, target: float, hi: float) -> float:
    """The ``mu`` in [0, hi] where the decreasing ``f(mu)`` crosses ``target``, by bisection."""
    lo = 0.0
    for _ in range(100):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if f(mid) > target else (lo, mid)
    return (lo + hi) / 2


def poisson_interval(count: int, exposure: float, level: float = 0.95) -> tuple[float, float]:
    """Exact (Garwood) interval of a rate ``count / exposure`` (e.g. takeovers per driven minute).

    Events in one episode are not independent, so this is the interval of a Poisson process:
    a lower bound on the real uncertainty, still far more honest than a bare rate.
    """
    if count < 0 or not exposure > 0:
        return (math.nan, math.nan)
    alpha = (1 - level) / 2
    hi_mu = 10.0 * (count + 10)
    lower = 0.0 if count == 0 else _solve(lambda m: _poisson_cdf(count - 1, m), 1 - alpha, hi_mu)
    upper = _solve(lambda m: _poisson_cdf(count, m), alpha, hi_mu)
    return (lower / exposure, upper / exposure)


@dataclass(frozen=True)
class Comparison:
    """One paired test of policy ``a`` against policy ``b`` on one metric (an entry of ``comparisons``).

    Attributes:
        a, b: policy names.
        metric: the metric compared (``collision_rate``, ``mean_speed_mps``, ``progress_m``...).
        test: :data:`MCNEMAR` or :data:`PAIRED_BOOTSTRAP`.
        n: shared seeds the test is over.
        p_value: two-sided.
        value_a, value_b: each policy's value over those seeds (a rate for collisions).
        difference: ``value_a - value_b``.
        ci95: the difference's 95% interval (bootstrap), or None (McNemar tests no interval).
        only_a, only_b: discordant seeds (McNemar's b and c), or None for a bootstrap.
        ci95_a, ci95_b: each side's Wilson interval for a rate, or None.
    """

    a: str
    b: str
    metric: str
    test: str
    n: int
    p_value: float
    value_a: float
    value_b: float
    difference: float
    ci95: tuple[float, float] | None = None
    only_a: int | None = None
    only_b: int | None = None
    ci95_a: tuple[float, float] | None = None
    ci95_b: tuple[float, float] | None = None

    @property
    def p_text(self) -> str:
        """The p-value as printed: a bootstrap's floor (2 / 2001 at 2000 resamples) reads as ``< 0.001``."""
        return (
            "< 0.001" if self.p_value < 0.001 and self.test == PAIRED_BOOTSTRAP else f"= {self.p_value:.3g}"
        )

    @property
    def significant(self) -> bool:
        """Significant at 5% (False when there was nothing to test)."""
        return self.n > 0 and self.p_value < 0.05


def compare_collisions(
    a: str, b: str, collided_a: Mapping[int, bool], collided_b: Mapping[int, bool]
) -> Comparison:
    """Exact McNemar on the seeds both drove (per-seed collision flags)."""
    paired = paired_collisions(collided_a, collided_b)
    shared = sorted(set(collided_a) & set(collided_b))
    ka, kb = sum(collided_a[s] for s in shared), sum(collided_b[s] for s in shared)
    n = paired.n
    rate_a, rate_b = (ka / n, kb / n) if n else (math.nan, math.nan)
    return Comparison(a, b, "collision_rate", MCNEMAR, n, paired.p_value, rate_a, rate_b, rate_a - rate_b,
                      only_a=paired.only_a, only_b=paired.only_b,
                      ci95_a=wilson_interval(ka, n), ci95_b=wilson_interval(kb, n))  # fmt: skip


def compare_pooled(
    a: str, b: str, collided_a: Mapping[int, Mapping[int, bool]], collided_b: Mapping[int, Mapping[int, bool]]
) -> Comparison:
    """Exact McNemar over every (network seed, episode seed) pair both drove.

    ``collided_a``, ``collided_b``: per network seed, per-episode collision flags. One retraining moves a
    student's collision count by more than most settings do, so two settings are ranked over several
    network seeds at once, each network paired with the other setting's of the same seed.
    """
    networks = sorted(set(collided_a) & set(collided_b))
    return compare_collisions(
        a, b,
        {(k, e): c for k in networks for e, c in collided_a[k].items()},
        {(k, e): c for k in networks for e, c in collided_b[k].items()},
    )  # fmt: skip


def compare_means(
    a: str, b: str, metric: str, values_a: Mapping[int, float], values_b: Mapping[int, float],
    *, rng: np.random.Generator,
) -> Comparison:  # fmt: skip
    """Paired bootstrap of a per-episode value (keyed by seed) on the seeds both drove."""
    shared = sorted(set(values_a) & set(values_b))
    d = paired_bootstrap(
        np.array([values_a[s] for s in shared]), np.array([values_b[s] for s in shared]), rng=rng
    )
    return Comparison(
        a, b, metric, PAIRED_BOOTSTRAP, d.n, d.p_value, d.mean_a, d.mean_b, d.difference, d.ci95
    )
