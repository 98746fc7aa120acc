"""The horizon experiment's statistics: power-law fits of the gap against H, their bootstrap, the plot.

Pure functions of the costs :mod:`.horizon` measures, so they are tested on synthetic arrays.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

POLICIES = ("bc", "dagger")


def fit_exponent(horizons: Sequence[float], gaps: Sequence[float]) -> tuple[float, float] | None:
    """(k, log c) of the least-squares line log gap = log c + k log H over the positive gaps; None if < 2."""
    h, g = np.asarray(horizons, np.float64), np.asarray(gaps, np.float64)
    keep = g > 0
    if keep.sum() < 2:
        return None
    k, log_c = np.polyfit(np.log(h[keep]), np.log(g[keep]), 1)
    return float(k), float(log_c)


def two_level_bootstrap(
    runs: Sequence[np.ndarray], *, rng: np.random.Generator, replicates: int = 2000
) -> tuple[float, tuple[float, float]]:
    """Mean of per-episode values over K training runs and its 95% percentile interval.

    ``runs[k]`` holds run k's ``(n_k,)`` episode values (collision flags, costs). Each replicate draws
    K runs with replacement, then each drawn run's episodes with replacement, so the interval covers
    the spread between training runs as well as evaluation noise. The point is the mean over runs.
    """
    runs = [np.asarray(r, np.float64) for r in runs if len(r)]
    if not runs:
        return float("nan"), (float("nan"), float("nan"))
    point = float(np.mean([r.mean() for r in runs]))
    draws = np.empty(replicates)
    for i in range(replicates):
        chosen = rng.integers(0, len(runs), len(runs))
        draws[i] = np.mean([runs[k][rng.integers(0, len(runs[k]), len(runs[k]))].mean() for k in chosen])
    return point, (float(np.percentile(draws, 2.5)), float(np.percentile(draws, 97.5)))


def bootstrap_exponent(
    horizons: Sequence[float],
    student_costs: Sequence[np.ndarray],
    expert_costs: Sequence[np.ndarray],
    *,
    rng: np.random.Generator,
    replicates: int = 2000,
) -> dict:
    """Exponent, its 95% percentile interval, and the per-H gap intervals, resampling what varies.

    ``student_costs[i]`` is ``(n,)`` (one training run at H_i) or ``(K, n)`` (K training runs on
    disjoint training seeds, each evaluated on the same n episodes); ``expert_costs[i]`` is ``(n,)``.
    Each replicate draws K training runs with replacement, then each run's episodes with
    replacement, so the interval covers training-seed variation as well as evaluation noise.
    """
    runs = [np.atleast_2d(np.asarray(c, np.float64)) for c in student_costs]
    point = [c.mean() - e.mean() for c, e in zip(runs, expert_costs, strict=True)]
    fit = fit_exponent(horizons, point)
    slopes, gap_draws, dropped = [], [], 0
    for _ in range(replicates):
        gaps = []
        for c, e in zip(runs, expert_costs, strict=True):
            chosen = c[rng.integers(0, c.shape[0], c.shape[0])]
            student = np.mean([row[rng.integers(0, len(row), len(row))].mean() for row in chosen])
            gaps.append(student - rng.choice(e, len(e)).mean())
        gap_draws.append(gaps)
        dropped += int(sum(g <= 0 for g in gaps) > 0)
        replicate = fit_exponent(horizons, gaps)
        if replicate is not None:
            slopes.append(replicate[0])
    draws = np.asarray(gap_draws)
    per_run = [fit_exponent(horizons, [c[k].mean() - e.mean() for c, e in zip(runs, expert_costs, strict=True)])
               for k in range(min(c.shape[0] for c in runs))]  # fmt: skip
    return {
        "gaps": [float(g) for g in point],
        "gap_ci95": [[float(np.percentile(draws[:, i], q)) for q in (2.5, 97.5)] for i in range(len(point))],
        "exponent": fit[0] if fit else None,
        "log_c": fit[1] if fit else None,
        "exponent_ci95": [float(np.percentile(slopes, q)) for q in (2.5, 97.5)] if slopes else None,
        "exponent_per_training_seed": [f[0] if f else None for f in per_run],
        "training_seeds": min(c.shape[0] for c in runs),
        "replicates": replicates,
        "replicates_with_a_nonpositive_gap": dropped,
        "replicates_without_a_fit": replicates - len(slopes),
    }


def plot(result: dict, path: Path) -> Path:
    """Gap against H on log-log axes, 95% bootstrap bands and the fitted power laws."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    h = np.asarray(result["horizons"], np.float64)
    fig, ax = plt.subplots(figsize=(6, 4))
    for name, color in zip(POLICIES, ("tab:red", "tab:blue"), strict=True):
        fit = result["fits"][name]
        low, high = np.asarray(fit["gap_ci95"]).T
        floor = 1e-2
        ax.fill_between(h, np.maximum(low, floor), np.maximum(high, floor), color=color, alpha=0.2)
        ax.plot(h, np.maximum(fit["gaps"], floor), "o-", color=color, label=f"{name.upper()} gap")
        if fit["exponent"] is not None:
            ci = fit["exponent_ci95"] or [math.nan, math.nan]
            ax.plot(
                h, np.exp(fit["log_c"]) * h ** fit["exponent"], "--", color=color,
                label=f"{name.upper()} fit H^{fit['exponent']:.2f} [{ci[0]:.2f}, {ci[1]:.2f}]",
            )  # fmt: skip
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("horizon H [decisions]")
    ax.set_ylabel("J(student) - J(expert) [cost]")
    ax.set_title(f"{result['scenario']}: gap vs horizon, {result['label_budget']} labels")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
