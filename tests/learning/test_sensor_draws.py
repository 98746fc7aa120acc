"""``student.sensor_draws``: students train on several sensor draws of each labelled state; labels stay labels."""

from __future__ import annotations

import json

import pytest
from pydantic import ValidationError

from drive_il.config import StudentConfig
from drive_il.learning.pipeline import run_job

from .conftest import tiny_highway


@pytest.mark.parametrize("draws", [0, 17])
def test_sensor_draws_out_of_range_are_refused(draws):
    with pytest.raises(ValidationError, match="sensor_draws"):
        StudentConfig(sensor_draws=draws)


def test_a_real_job_trains_every_student_on_its_draws_and_counts_the_labels_once(tmp_path):
    scenario = tiny_highway(
        duration_s=3, epochs=1, hidden=(8,),
        dagger={"demo_episodes": 2, "rounds": 1, "episodes_per_round": 2, "eval_episodes": 1,
                "final_eval_episodes": 1},
    )  # fmt: skip
    scenario = scenario.model_copy(
        update={"student": scenario.student.model_copy(update={"sensor_draws": 3, "final_ensemble": None})}
    )
    run = run_job(scenario, tmp_path / "run", on_event=lambda message: None)
    rounds = json.loads((run / "rounds.json").read_text())
    for k, stats in enumerate(rounds):
        training = json.loads((run / f"policy_{k}" / "card.json").read_text())["training"]
        assert training["sensor_draws"] == 3
        assert training["samples"] + training["validation_samples"] == 3 * stats["labels"]
    bc = list(run.glob("bc_*"))
    assert len(bc) == 2, "BC at round 0's budget and at round 1's"
    for folder in bc:
        training = json.loads((folder / "card.json").read_text())["training"]
        assert training["sensor_draws"] == 3
        assert training["samples"] + training["validation_samples"] == 3 * int(folder.name.split("_")[1])
