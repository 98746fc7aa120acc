"""benchmarks/retrain_seeds.py --final and --all-demos, on a real tiny main job."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from drive_il.learning.pipeline import run_job
from drive_il.scenarios import load_scenario

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "retrain_seeds.py"


def tiny() -> dict:
    """The highway scenario with 2-second episodes and the smallest job; final students of 2 networks, trained
    on 2 sensor draws of every state (the job's path that a plain retraining would miss)."""
    doc = load_scenario("highway").model_dump(mode="json")
    doc["road"]["duration_s"] = 2
    doc["student"] |= {"epochs": 1, "hidden": [8], "final_ensemble": 2, "seed": 3, "sensor_draws": 2}
    doc["dagger"] |= {"demo_episodes": 1, "rounds": 1, "episodes_per_round": 2, "eval_episodes": 2,
                      "final_eval_episodes": 2}  # fmt: skip
    return doc | {"name": "tiny"}


@pytest.fixture(scope="module")
def job(tmp_path_factory) -> tuple[Path, Path]:
    """(scenario file, run folder) of one tiny main job."""
    out = tmp_path_factory.mktemp("retrain_seeds")
    scenario = out / "tiny.yaml"
    scenario.write_text(yaml.safe_dump(tiny()))
    return scenario, run_job(load_scenario(scenario), out / "run", on_event=lambda message: None)


def retrain(job: tuple[Path, Path], out: Path, *flags: str) -> subprocess.CompletedProcess:
    scenario, run = job
    command = [sys.executable, str(SCRIPT), str(run), "--scenario", str(scenario), "--seeds", "3",
               "--start", "200000", "--episodes", "2", "--workers", "1", "--out", str(out), *flags]  # fmt: skip
    return subprocess.run(command, capture_output=True, text=True)


def card(folder: Path) -> dict:
    return json.loads((folder / "card.json").read_text())


def test_final_retrains_the_jobs_own_final_student_bit_for_bit(job, tmp_path):
    done = retrain(job, tmp_path / "final", "--final")
    assert done.returncode == 0, done.stderr
    own = job[1] / "policy_1"
    retrained = tmp_path / "final" / "seed_3"
    assert (retrained / "weights.safetensors").read_bytes() == (own / "weights.safetensors").read_bytes()
    assert len(card(retrained)["members"]) == 2
    for key in ("safety_threshold", "lane_change_threshold", "ensemble_veto"):
        assert card(retrained)[key] == card(own)[key]
    assert f"{own}: " in done.stdout and f"{retrained}: " in done.stdout  # driven side by side


def test_without_final_each_seed_is_one_network(job, tmp_path):
    done = retrain(job, tmp_path / "single")
    assert done.returncode == 0, done.stderr
    assert "members" not in card(tmp_path / "single" / "seed_3")


def test_all_demos_trains_on_bcs_demonstrations_too(job, tmp_path):
    done = retrain(job, tmp_path / "all", "--final", "--all-demos")
    assert done.returncode == 0, done.stderr
    own = card(job[1] / "policy_1")["training"]
    bc = max(job[1].glob("bc_*"), key=lambda p: int(p.name.split("_")[1]))
    more = card(tmp_path / "all" / "seed_3")["training"]
    assert sorted(more["seeds"]) == sorted(set(own["seeds"]) | set(card(bc)["training"]["seeds"]))
    assert more["samples"] > own["samples"]


def test_final_with_ensembles_is_one_line_and_exit_2(tmp_path):
    done = retrain((tmp_path / "x.yaml", tmp_path / "no-run"), tmp_path / "x", "--final", "--ensembles", "3")
    assert done.returncode == 2
    assert (
        done.stderr.strip()
        == "--ensembles with --final: each retrained final student is already its ensemble"
    )


def test_a_bad_seed_list_is_one_line_and_exit_2(tmp_path):
    done = subprocess.run([sys.executable, str(SCRIPT), "run", "--scenario", "highway", "--seeds", "0,x",
                           "--start", "0", "--out", str(tmp_path)], capture_output=True, text=True)  # fmt: skip
    assert done.returncode == 2 and "'0,x': expected comma-separated integers" in done.stderr
    assert "Traceback" not in done.stderr


@pytest.mark.parametrize(
    ("items", "final", "message"),
    [
        (["decisive_weight"], False, "'decisive_weight': expected FIELD=VALUE"),
        (
            ["decisive_wieght=3"],
            False,
            "decisive_wieght: unknown key \\(did you mean 'decisive_weight'\\?\\)",
        ),
        (["decisive_weight=much"], False, "decisive_weight: Input should be a valid number"),
        (["safety_threshold=0.1"], True, "safety_threshold: --final uses final_safety_threshold instead"),
        (["ensemble=3"], True, "ensemble: --final uses final_ensemble instead"),
    ],
)
def test_bad_settings_are_refused_by_name(benchmark_script, items, final, message):
    with benchmark_script("retrain_seeds") as module, pytest.raises(ValueError, match="^" + message):
        module.parse_settings(items, load_scenario("highway"), final=final)


def test_settings_that_the_final_student_keeps_are_accepted(benchmark_script):
    with benchmark_script("retrain_seeds") as module:
        scenario = load_scenario("highway")
        assert module.parse_settings(["safety_threshold=0.1"], scenario, final=False) == {
            "safety_threshold": "0.1"
        }
        assert module.parse_settings(["final_ensemble=8", "decisive_weight=5"], scenario, final=True) == {
            "final_ensemble": "8",
            "decisive_weight": "5",
        }
