"""Seed ranges: bounded at load, pairwise disjoint, and every shipped scenario names a validation range."""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from drive_il.config_seeds import MAX_SEED, SeedRange, Seeds
from drive_il.scenarios import load_scenario, shipped_scenarios


def _range(start: int, count: int) -> dict:
    return {"start": start, "count": count}


def test_every_shipped_scenario_names_three_disjoint_ranges():
    for name in shipped_scenarios():
        seeds = load_scenario(name).seeds
        assert set(seeds.ranges()) == {"train", "eval", "validation"}, name


@pytest.mark.parametrize(
    "range_, message",
    [
        (_range(-1, 5), "greater than or equal to 0"),
        (_range(10**30, 5), f"less than or equal to {MAX_SEED}"),
        (_range(MAX_SEED - 1, 5), "runs past the largest seed"),
        (_range(0, 0), "greater than or equal to 1"),
    ],
)
def test_a_range_outside_what_the_simulators_accept_is_refused(range_, message):
    with pytest.raises(ValidationError, match=message):
        SeedRange.model_validate(range_)


def test_the_last_seed_may_be_the_largest():
    assert SeedRange(start=MAX_SEED, count=1).span == range(MAX_SEED, MAX_SEED + 1)


@pytest.mark.parametrize(
    "validation, message",
    [
        (_range(5, 10), "train seeds [0, 10) overlap validation seeds [5, 15)"),
        (_range(105, 1), "eval seeds [100, 110) overlap validation seeds [105, 106)"),
    ],
)
def test_validation_overlapping_train_or_eval_is_refused(validation, message):
    with pytest.raises(ValidationError) as info:
        Seeds.model_validate({"train": _range(0, 10), "eval": _range(100, 10), "validation": validation})
    assert message in str(info.value)


def test_validation_is_optional_for_older_files():
    seeds = Seeds.model_validate({"train": _range(0, 10), "eval": _range(100, 10)})
    assert seeds.validation is None and set(seeds.ranges()) == {"train", "eval"}
