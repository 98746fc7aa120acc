"""The report of a real (tiny) ``drive-il run`` folder: every section, the paired comparisons, the new round logs."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import pytest

from drive_il import __version__
from drive_il.evaluation.metrics import mcnemar_exact_p
from drive_il.evaluation.plots import on_seeds
from drive_il.evaluation.run_report import RunFolderError, load_run, write_report
from drive_il.learning.pipeline import run_job
from drive_il.recording.doctor import check_log

from .conftest import tiny_highway

ROUNDS, EVAL, FINAL = 2, 2, 3


@pytest.fixture(scope="module")
def real_run(tmp_path_factory) -> Path:
    """The main job at its smallest: 2-second episodes, 1 demonstration, 2 rounds of 1 roll-out (about 10 s)."""
    scenario = tiny_highway(
        duration_s=2, epochs=1, hidden=(8,),
        dagger={"demo_episodes": 1, "rounds": ROUNDS, "episodes_per_round": 1, "eval_episodes": EVAL,
                "final_eval_episodes": FINAL},
    )  # fmt: skip
    return run_job(scenario, tmp_path_factory.mktemp("run") / "run", on_event=lambda message: None)


def _section(run_dir: Path, title: str) -> str:
    return (run_dir / "summary.md").read_text().split(f"## {title}\n", 1)[1].split("\n## ", 1)[0]


def test_every_section_is_there_and_every_figure_embedded(real_run):
    md = (real_run / "summary.md").read_text()
    for title in ("Findings", "Policies", "Paired comparisons", "DAgger rounds",
                  "Realizability gap and distribution-shift gap", "Decision time"):  # fmt: skip
        assert f"## {title}\n" in md, title
    page = (real_run / "report.html").read_text()
    crashes = [c for c in json.loads((real_run / "run.json").read_text())["clips"] if c["kind"] == "crash"]
    # label budget, rounds, training curves, and one thumbnail per crash
    assert page.count("data:image/png;base64,") == 3 + len(crashes)
    assert page.count("data:image/gif;base64,") == 3  # best, worst, BC and DAgger on one seed
    meta = json.loads((real_run / "run.json").read_text())
    assert f"drive-il {__version__} at commit {meta['commit']}" in page and meta["command"] in page


def test_every_crash_of_the_final_policies_has_its_picture_drawn_from_a_clean_log(real_run):
    meta = json.loads((real_run / "run.json").read_text())
    run = load_run(real_run)
    finals = [run.policies["expert"], run.bc, run.dagger]
    expected = sorted((p.name, e.seed) for p in finals for e in p.episodes if e.collided and not e.error)
    crashes = sorted((c["policies"][0], c["seed"]) for c in meta["clips"] if c["kind"] == "crash")
    assert crashes == expected
    logs = {log for c in meta["clips"] for log in c["logs"]}
    assert logs and all(check_log(real_run / log) == [] for log in logs)
    kinds = [c["kind"] for c in meta["clips"]]
    assert kinds[:3] == ["best", "worst", "pair"]
    animated = [c for c in meta["clips"] if c["kind"] != "crash"]
    assert all(c["frames"] == "simulated" for c in animated), "the animations' logs carry every physics step"
    thumbs = [c for c in meta["clips"] if c["kind"] == "crash" and c["frames"] != "simulated"]
    assert all("_stills" in log for c in thumbs for log in c["logs"]), "a thumbnail alone: no physics steps"


def test_metrics_json_keeps_its_keys_and_adds_paired_comparisons(real_run):
    doc = json.loads((real_run / "metrics.json").read_text())
    assert {"scenario", "policies", "decision_time", "comparisons"} <= set(doc)
    assert {"bc", "dagger", "expert", "autopilot"} <= set(doc["policies"])
    run = load_run(real_run)
    d, b = run.dagger, run.bc
    tests = {(c["a"], c["b"], c["metric"]): c for c in doc["comparisons"]}
    collisions = tests[(d.name, b.name, "collision_rate")]
    assert {"a", "b", "metric", "test", "n", "p_value"} <= set(collisions)
    assert collisions["test"] == "exact McNemar" and collisions["n"] == FINAL
    assert collisions["p_value"] == mcnemar_exact_p(collisions["only_a"], collisions["only_b"])
    speed = tests[(d.name, b.name, "mean_speed_mps")]
    assert speed["test"] == "paired bootstrap" and speed["n"] == FINAL
    assert speed["ci95"][0] <= speed["difference"] <= speed["ci95"][1]
    assert (d.name, "expert", "collision_rate") in tests


def test_the_expert_on_the_students_information_is_evaluated_paired_and_found(real_run):
    run = load_run(real_run)
    on_sensor = run.policies["expert-on-sensor"]
    assert len(on_sensor.driven) == EVAL and on_sensor.networks is None
    tests = {
        (c["a"], c["b"], c["metric"])
        for c in json.loads((real_run / "metrics.json").read_text())["comparisons"]
    }
    assert {
        ("expert-on-sensor", "expert", "collision_rate"),
        (run.dagger.name, "expert-on-sensor", "collision_rate"),
    } <= tests
    (finding,) = [f for f in _section(real_run, "Findings").splitlines() if "expert-on-sensor" in f]
    rate = r"\d+\.\d% \[\d+\.\d, \d+\.\d%\]"
    # both rates on the EVAL seeds both drove (the expert drove FINAL), the speed on them too
    assert re.search(
        rf"collides in {rate} of {EVAL} episodes, the expert in {rate} of the same, at \d+% of the expert's speed on them",
        finding,
    )
    assert (
        f"Paired on the {EVAL} seeds both drove: only the planner on the student's information collided on"
        in finding
    )
    assert f"The final DAgger student against it, paired on the {EVAL} seeds both drove" in finding


def test_every_rate_in_the_policy_table_and_findings_has_its_interval(real_run):
    rows = [
        line.split(" | ") for line in _section(real_run, "Policies").splitlines() if line.startswith("| ")
    ][2:]
    assert rows and all(re.fullmatch(r"\d+\.\d% \[\d+\.\d, \d+\.\d%\]", r[4]) for r in rows)  # collisions
    findings = _section(real_run, "Findings")
    rates = re.findall(
        r"(?:collides in|collision rate of|ended in a collision:) \d+\.\d%( \[\d+\.\d, \d+\.\d%\])?", findings
    )
    assert len(rates) >= 6 and all(rates), "every collision rate in the findings carries its Wilson interval"


def test_the_budget_plot_measures_every_policy_on_the_shared_seeds(real_run):
    run = load_run(real_run)
    shared = run.shared_seeds()
    assert len(shared) == EVAL and len(run.dagger.driven) == FINAL
    assert {on_seeds(p, shared).n for p in run.policies.values()} == {EVAL}


def test_rounds_log_takeovers_by_trigger_exposure_and_the_report_shows_them(real_run):
    rounds = json.loads((real_run / "rounds.json").read_text())
    for r in rounds[1:]:
        triggers = (
            r["takeovers_predicted_collision"] + r["takeovers_low_ttc"] + r["takeovers_disagreement_in_risk"]
        )
        assert triggers == r["takeovers"] and r["driven_min"] > 0 and r["steps"] > 0
        assert r["takeovers_per_min"] == pytest.approx(r["takeovers"] / r["driven_min"])
        assert r["holdout_states"] > 0
    table = _section(real_run, "DAgger rounds")
    assert "| 0 | 1.00 |" in table and "expert demonstrations" in table
    assert re.search(r"\| \d+/1: \d+\.\d% \[", table), "collisions during collection, with n and Wilson"


def test_both_gaps_are_named_and_bc_has_its_held_out_agreement(real_run):
    meta = json.loads((real_run / "run.json").read_text())
    assert [h["policy"] for h in meta["realizability"]] == [f"bc_{n}" for n in meta["label_budgets"]]
    assert all(0.0 <= h["agreement_on_expert"] <= 1.0 for h in meta["realizability"])
    table = _section(real_run, "Realizability gap and distribution-shift gap")
    assert (
        "realizability gap (1 - held-out agreement)" in table
        and "distribution-shift gap (held-out - own)" in table
    )
    assert all(f"| {h['policy']} |" in table for h in meta["realizability"])


def test_a_malformed_field_is_one_line_naming_file_and_field(real_run, tmp_path):
    broken = tmp_path / "broken"
    shutil.copytree(real_run, broken, ignore=shutil.ignore_patterns("*.mcap"))
    file = broken / "eval" / "expert.json"
    doc = json.loads(file.read_text())
    doc["summary"]["mean_speed_mps"] = "fast"
    file.write_text(json.dumps(doc))
    with pytest.raises(
        RunFolderError, match=r"expert\.json: summary\.mean_speed_mps: expected a number, got 'fast'"
    ):
        write_report(broken)


def test_an_unknown_folder_names_what_is_missing(tmp_path):
    with pytest.raises(
        RunFolderError,
        match=r"run\.json: missing, and no rounds\.json, exp_weights\.json, select\.json, horizon\.json",
    ):
        write_report(tmp_path)


def test_a_dagger_folder_gets_its_rounds(real_run, tmp_path):
    """`drive-il dagger` writes rounds.json and policy_K/ but no evaluations: the report shows the rounds."""
    folder = tmp_path / "dagger"
    folder.mkdir()
    shutil.copy(real_run / "rounds.json", folder)
    shutil.copytree(real_run / "policy_1", folder / "policy_1")
    paths = write_report(folder)
    md = paths.summary_md.read_text()
    assert (
        md.startswith("# drive-il dagger: dagger") and "## DAgger rounds\n" in md and "## Policies" not in md
    )
    assert "Realizability gap (1 - agreement" in md
    assert (
        paths.html.read_text().count("data:image/png;base64,") == 2
    )  # rounds and policy_1's training curves


def test_the_report_tells_the_final_ensembles_from_the_one_network_students(real_run):
    """The shipped highway scenario's final students are five networks each (``student.final_ensemble``)."""
    run = load_run(real_run)
    assert run.dagger.networks == run.bc.networks == 5
    assert run.policies["dagger_round_0"].networks == run.policies[f"dagger_round_{ROUNDS - 1}"].networks == 1
    assert run.policies["expert"].networks is None
    md = (real_run / "summary.md").read_text()
    found = _section(real_run, "Findings")
    assert re.search(rf"DAgger round {ROUNDS} \(\d+ labels, 5 networks\) has", found)
    assert re.search(r"vs BC's \d+\.\d% \[[^]]+\] at \d+ labels, 5 networks", found)
    rows = {
        line.split(" | ")[0].lstrip("| "): line.split(" | ")
        for line in _section(real_run, "Policies").splitlines()
        if line.startswith("| ")
    }
    assert rows[run.dagger.name][2] == "5" and rows["dagger_round_0"][2] == "1" and rows["expert"][2] == "-"
    assert json.loads((real_run / "metrics.json").read_text())["policies"]["dagger"]["networks"] == 5
    assert md.count("networks") >= 3
