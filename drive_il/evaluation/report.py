"""Human-readable tables of :class:`~drive_il.evaluation.metrics.Summary` rows."""

from __future__ import annotations

import math
from collections.abc import Sequence

from rich.markup import escape
from rich.table import Table

from drive_il.evaluation.metrics import Summary


def _num(value: float, digits: int = 2) -> str:
    return "-" if not math.isfinite(value) else f"{value:.{digits}f}"


def _rate(rate: float, ci: tuple[float, float]) -> str:
    if not math.isfinite(rate):
        return "-"
    return f"{100 * rate:.1f}% [{100 * ci[0]:.1f}, {100 * ci[1]:.1f}]"


def summary_table(rows: Sequence[Summary], *, title: str = "") -> Table:
    """One row per (scenario, policy). Decision time '-' means the simulator's own model decided.

    ``errors`` counts the episodes the simulator refused; every other column is over the rest.
    ``destination``: share of episodes that reached the lane to the ego's destination (the exit
    taken), '-' in scenarios without one.
    """
    table = Table(title=title or None)
    for column in (
        "scenario", "policy", "episodes", "errors", "collisions (95% CI)", "off-road", "speed [m/s]",
        "progress [m]", "destination", "return", "min TTC [s]", "jerk [m/s^3]", "lane ch./min", "decide ms (mean/p95)",
    ):  # fmt: skip
        table.add_column(escape(column), justify="left" if column in ("scenario", "policy") else "right")
    for s in rows:
        table.add_row(
            escape(s.scenario),
            escape(s.policy),
            str(s.episodes),
            str(s.errors),
            escape(_rate(s.collision_rate, s.collision_rate_ci95)),
            f"{100 * s.offroad_rate:.1f}%",
            f"{_num(s.mean_speed_mps)} ± {_num(s.mean_speed_ci95_mps)}",
            _num(s.progress_m, 0),
            escape(_rate(s.destination_rate, s.destination_rate_ci95)),
            _num(s.mean_return),
            _num(s.min_ttc_s),
            _num(s.jerk_mps3),
            _num(s.lane_changes_per_min),
            f"{_num(s.decision_ms_mean, 3)} / {_num(s.decision_ms_p95, 3)}",
        )
    return table
