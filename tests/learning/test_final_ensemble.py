"""``student.final_ensemble``: a job's final students are ensembles, the round students that drive its roll-outs are not."""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from drive_il.config import StudentConfig
from drive_il.learning.pipeline import run_job
from drive_il.learning.students import Student
from drive_il.scenarios import load_scenario

from .conftest import tiny_highway


def test_the_final_settings_change_only_the_network_count():
    single = StudentConfig(final_ensemble=3)
    final = single.for_final()
    assert (single.ensemble, final.ensemble) == (1, 3)
    assert final.model_dump(exclude={"ensemble"}) == single.model_dump(exclude={"ensemble"})
    plain = StudentConfig()
    assert plain.for_final() is plain
    assert StudentConfig(ensemble=2, final_ensemble=2).for_final().ensemble == 2


def test_the_final_safety_threshold_is_the_final_students_alone():
    config = StudentConfig(final_ensemble=3, final_safety_threshold=0.2, final_lane_change_threshold=0.03)
    final = config.for_final()
    assert (config.safety_threshold, final.safety_threshold, final.ensemble) == (0.05, 0.2, 3)
    assert (config.lane_change_threshold, final.lane_change_threshold) == (None, 0.03)
    changed = {"ensemble", "safety_threshold", "lane_change_threshold"}
    assert final.model_dump(exclude=changed) == config.model_dump(exclude=changed)
    with pytest.raises(ValidationError, match="final_safety_threshold"):
        StudentConfig(final_safety_threshold=1.0)
    with pytest.raises(ValidationError, match="lane_change_threshold"):
        StudentConfig(lane_change_threshold=0.0)


def test_a_final_ensemble_of_continuous_students_is_refused():
    base = load_scenario("lane-keeping")
    doc = {**base.model_dump(), "student": {**base.student.model_dump(), "final_ensemble": 2}}
    with pytest.raises(
        ValidationError, match=r"student\.final_ensemble: 2 needs action\.space: discrete_meta"
    ):
        base.model_validate(doc)


def test_a_real_job_trains_its_last_dagger_and_bc_students_as_ensembles_and_the_others_alone(tmp_path):
    rounds = 2
    scenario = tiny_highway(
        duration_s=2, epochs=1, hidden=(8,),
        dagger={"demo_episodes": 1, "rounds": rounds, "episodes_per_round": 1, "eval_episodes": 1,
                "final_eval_episodes": 1},
    )  # fmt: skip
    scenario = scenario.model_copy(
        update={"student": scenario.student.model_copy(update={"ensemble": 1, "final_ensemble": 2})}
    )
    run = run_job(scenario, tmp_path / "run", on_event=lambda message: None)
    members = {p.name: len(Student.load(p).members) for p in run.iterdir() if (p / "card.json").is_file()}
    assert members["policy_0"] == members["policy_1"] == 1
    assert members[f"policy_{rounds}"] == 2
    bc = sorted((name for name in members if name.startswith("bc_")), key=lambda n: int(n.split("_")[1]))
    assert [members[name] for name in bc] == [1] * (len(bc) - 1) + [2]
