"""The seed plan on synthetic ranges: where each part of a job takes its seeds, and one line when they do not fit."""

from __future__ import annotations

import pytest

from drive_il.config import DAggerConfig
from drive_il.config_seeds import Seeds
from drive_il.errors import ConfigError
from drive_il.seed_plan import (
    HOLDOUT_EPISODES,
    check_plan,
    dagger_rollouts,
    demonstrations,
    first,
    main_job_plan,
    plan_problems,
    round_seeds,
)

DAGGER = DAggerConfig(demo_episodes=2, rounds=2, episodes_per_round=3, eval_episodes=4)


def seeds(train=(0, 100), eval_=(1000, 50), validation=(2000, 20)) -> Seeds:
    doc = {"train": {"start": train[0], "count": train[1]}, "eval": {"start": eval_[0], "count": eval_[1]}}
    if validation is not None:
        doc["validation"] = {"start": validation[0], "count": validation[1]}
    return Seeds.model_validate(doc)


def messages(uses, s: Seeds) -> list[str]:
    return [str(p) for p in plan_problems(uses, s, source="s.yaml")]


def test_the_main_job_takes_demonstrations_first_and_roll_outs_last():
    demos, held, rollouts, evaluations = main_job_plan(seeds(), DAGGER)
    assert list(demos.seeds) == list(range(0, 2 + 2 * 3))
    assert list(held.seeds) == list(range(8, 8 + HOLDOUT_EPISODES))
    assert list(rollouts.seeds) == list(range(94, 100))
    assert [round_seeds(rollouts, k, 3) for k in (1, 2)] == [[94, 95, 96], [97, 98, 99]]
    assert list(evaluations.seeds) == [1000, 1001, 1002, 1003] and evaluations.range == "eval"
    assert messages(main_job_plan(seeds(), DAGGER), seeds()) == []


def test_the_exact_fit_is_accepted_and_one_seed_less_is_one_line():
    need = 2 + 2 * 3 + HOLDOUT_EPISODES + 2 * 3
    assert messages(main_job_plan(seeds(train=(0, need)), DAGGER), seeds(train=(0, need))) == []
    small = seeds(train=(0, need - 1))
    (line,) = messages(main_job_plan(small, DAGGER), small)
    assert line.startswith(
        f"s.yaml: seeds.train: [0, {need - 1}) holds {need - 1} seeds, the job needs {need}: "
    )
    assert "6 DAgger roll-outs (dagger.rounds x dagger.episodes_per_round)" in line


def test_the_issue_ranges_are_refused_before_anything_runs():
    # train 1000-1004 beside eval 0-999 rolled out on eval seeds 998, 999 and on demonstration seeds.
    s = seeds(train=(1000, 5), eval_=(0, 1000), validation=None)
    with pytest.raises(ConfigError) as info:
        check_plan(main_job_plan(s, DAGGER), s, source="s.yaml")
    assert str(info.value).startswith("s.yaml: seeds.train: [1000, 1005) holds 5 seeds, the job needs 18")
    # train 0-4: the roll-outs began at a negative seed.
    s = seeds(train=(0, 5))
    assert messages([dagger_rollouts(s, DAGGER)], s) == [
        "s.yaml: seeds.train: [0, 5) holds 5 seeds, the job needs 6: 6 DAgger roll-outs "
        "(dagger.rounds x dagger.episodes_per_round)"
    ]


def test_demonstrations_from_logs_must_be_training_seeds_apart_from_the_roll_outs():
    s = seeds(train=(0, 10))
    rollouts = dagger_rollouts(s, DAGGER)  # seeds 4..9
    assert messages([demonstrations([0, 1, 2]), rollouts], s) == []
    (line,) = messages([demonstrations([0, 5]), rollouts], s)
    assert "demonstrations (the demonstration logs) and DAgger roll-outs" in line and "the first 5" in line
    (line,) = messages([demonstrations([1000, 1001])], s)
    assert line == (
        "s.yaml: seeds.train: demonstrations (the demonstration logs) use seeds 1000 to 1001, outside train [0, 10)"
    )


def test_a_tuning_job_needs_a_validation_range():
    s = seeds(validation=None)
    (line,) = messages([first(s, "validation", 5, "candidate roll-outs", "--episodes")], s)
    assert line == "s.yaml: seeds.validation: missing; the job needs 5: 5 candidate roll-outs (--episodes)"
    s = seeds()
    assert list(first(s, "validation", 3, "candidate roll-outs", "--episodes").seeds) == [2000, 2001, 2002]


def test_an_empty_part_needs_nothing():
    s = seeds()
    assert messages([first(s, "eval", 0, "evaluations", "--episodes"), demonstrations([])], s) == []
