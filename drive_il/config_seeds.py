"""The ``seeds:`` section of a scenario: sealed, disjoint ranges for training, evaluation and tuning.

Kept apart from :mod:`drive_il.config` so the ranges and their bound live together. Every
episode is a pure function of its seed, so which seeds a job may touch is what keeps an
evaluation honest: training never sees an evaluation world, and tuning (choosing a threshold,
picking a candidate) happens on its own ``validation`` range, never on ``eval``. How a job lays
its seeds out inside the ranges, and the check that it fits, is :mod:`drive_il.seed_plan`.
"""

from __future__ import annotations

import itertools

from pydantic import BaseModel, ConfigDict, Field, model_validator

from drive_il.errors import ConfigError, Problem

MAX_SEED = 2**32 - 1
"""The largest episode seed. highway-env and numpy's SeedSequence take any size, but logs store
seeds as int64, torch's manual_seed stops at 64 bits and SUMO's --seed is a C int: 32 bits is a
bound every consumer accepts, and a scenario or option beyond it is refused when it is read."""


class _Frozen(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, use_enum_values=False)


class SeedRange(_Frozen):
    """Seeds ``start, start+1, ..., start+count-1``."""

    start: int = Field(ge=0, le=MAX_SEED)
    count: int = Field(ge=1, le=MAX_SEED + 1)

    @model_validator(mode="after")
    def _bounded(self) -> SeedRange:
        if self.stop - 1 > MAX_SEED:
            raise ValueError(f"[{self.start}, {self.stop}) runs past the largest seed {MAX_SEED} (2**32 - 1)")
        return self

    @property
    def stop(self) -> int:
        return self.start + self.count

    @property
    def span(self) -> range:
        return range(self.start, self.stop)

    def seeds(self, n: int | None = None) -> list[int]:
        """The first ``n`` seeds of the range (all of them when ``n`` is None)."""
        if n is not None and n > self.count:
            raise ConfigError([Problem("<seeds>", "", f"asked for {n} seeds, the range holds {self.count}")])
        return list(range(self.start, self.start + (self.count if n is None else n)))

    def overlaps(self, other: SeedRange) -> bool:
        return self.start < other.stop and other.start < self.stop

    def __str__(self) -> str:
        return f"[{self.start}, {self.stop})"


class Seeds(_Frozen):
    """Disjoint seed ranges: training never sees an evaluation world, tuning never sees either.

    ``validation`` is optional so that scenario files and logs written before it still load;
    every shipped scenario names one, and the commands that tune (``drive-il select``) refuse a
    scenario without it.
    """

    train: SeedRange
    eval: SeedRange
    validation: SeedRange | None = Field(
        default=None, description="tuning seeds: select's roll-outs, thresholds; never train or eval"
    )

    def ranges(self) -> dict[str, SeedRange]:
        """The named ranges this scenario has, by their field name."""
        named = {"train": self.train, "eval": self.eval, "validation": self.validation}
        return {name: r for name, r in named.items() if r is not None}

    @model_validator(mode="after")
    def _disjoint(self) -> Seeds:
        for (a, ra), (b, rb) in itertools.combinations(self.ranges().items(), 2):
            if ra.overlaps(rb):
                raise ValueError(f"{a} seeds {ra} overlap {b} seeds {rb}")
        return self
