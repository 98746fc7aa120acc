"""Number formatting shared by the report's tables, findings and plots: '-' for what is not known."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence


def ok(*values: float | None) -> bool:
    """Every value is a finite number."""
    return all(v is not None and math.isfinite(v) for v in values)


def pct(x: float | None, digits: int = 1) -> str:
    return f"{100 * x:.{digits}f}%" if ok(x) else "-"


def num(x: float | None, digits: int = 2) -> str:
    return f"{x:.{digits}f}" if ok(x) else "-"


def text(x) -> str:
    return "-" if x is None else str(x)


def with_ci(value: float, ci: Sequence[float] | None, fmt: Callable[[float | None], str]) -> str:
    """``value [lo, hi]`` in ``fmt``; the bare value when the interval is unknown."""
    if ci is None or not ok(*ci):
        return fmt(value)
    return f"{fmt(value)} [{fmt(ci[0]).rstrip('%')}, {fmt(ci[1])}]"


def rate_ci(rate: float, ci: Sequence[float] | None, digits: int = 1) -> str:
    """A rate with its (Wilson) interval: ``4.5% [2.4, 8.3%]``."""
    return with_ci(rate, ci, lambda x: pct(x, digits))
