"""Run reports on synthetic run folders: files, keys, aliases, and findings that follow the numbers."""

from __future__ import annotations

import json
import re
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest

from drive_il.evaluation.metrics import Summary, mcnemar_exact_p, mean_ci95, wilson_interval
from drive_il.evaluation.run_report import RunFolderError, findings, load_run, write_report

EPISODES = 20
# A 2x1 two-frame GIF: enough for the report to embed, no imaging library needed.
GIF = bytes.fromhex(
    "4749463839610200010081000000000000000000000000000021ff0b4e45545343415045322e30030100000021f9"
    "04000a0000002c000000000200010000080500010008080021f904010a0001002c000000000200010081ffffff00"
    "000000000000000008050001000808003b"
)


def _policy(name: str, collision_rate: float, speed_mps: float, labels: int | None, decision_ms):
    """An eval JSON whose summary agrees with its episodes (so bootstrap CIs bracket the summary)."""
    collisions = round(collision_rate * EPISODES)
    speeds = speed_mps + np.linspace(-1.0, 1.0, EPISODES)
    episodes = [
        {
            "seed": 1000 + i,
            "collided": i < collisions,
            "offroad": False,
            "mean_speed_mps": float(speeds[i]),
            "progress_m": float(40.0 * speeds[i]),
            "return": float(30.0 - 10.0 * (i < collisions)),
            "min_ttc_s": 2.0 + 0.1 * i,
            "steps": 40,
        }
        for i in range(EPISODES)
    ]
    mean_speed, half = mean_ci95(speeds)
    summary = {
        "scenario": "highway",
        "policy": name,
        "episodes": EPISODES,
        "errors": 0,
        "steps": 40 * EPISODES,
        "collision_rate": collisions / EPISODES,
        "collision_rate_ci95": list(wilson_interval(collisions, EPISODES)),
        "offroad_rate": 0.0,
        "error_rate": 0.0,
        "mean_speed_mps": mean_speed,
        "mean_speed_ci95_mps": half,
        "progress_m": float(np.mean([e["progress_m"] for e in episodes])),
        "mean_return": float(np.mean([e["return"] for e in episodes])),
        "min_ttc_s": float(np.median([e["min_ttc_s"] for e in episodes])),
        "jerk_mps3": 0.8,
        "lane_changes_per_min": 1.5,
        "decision_ms_mean": decision_ms and decision_ms[0],
        "decision_ms_p95": decision_ms and decision_ms[1],
        "destination_rate": None,
        "destination_rate_ci95": [None, None],
    }
    return {"policy": name, "labels": labels, "summary": summary, "episodes": episodes}


def make_run(
    root: Path,
    *,
    bc: dict[int, tuple[float, float]],
    dagger: list[tuple[int, float, float]],
    expert: tuple[float, float] = (0.05, 25.0),
    gifs: bool = True,
    agreement_on_expert: float = 0.91,
) -> Path:
    """A run folder: ``bc`` maps labels -> (collision rate, speed); ``dagger`` lists (labels, rate, speed) per round."""
    (root / "eval").mkdir(parents=True)
    run = {
        "scenario": "highway",
        "scenario_hash": "abc123",
        "action_space": "discrete_meta",
        "sensor": "lidar",
        "eval_seeds": list(range(1000, 1000 + EPISODES)),
        "label_budgets": sorted(bc),
        "wall_time_s": 321.0,
        "command": "drive-il run highway --sensor lidar",
    }
    (root / "run.json").write_text(json.dumps(run))
    docs = [
        _policy("expert", *expert, None, (40.0, 75.0)),
        _policy("autopilot", 0.10, 22.0, None, None),
        *(_policy(f"bc_{n}", c, s, n, (0.2, 0.3)) for n, (c, s) in bc.items()),
        *(_policy(f"dagger_round_{k}", c, s, n, (0.2, 0.3)) for k, (n, c, s) in enumerate(dagger)),
    ]
    for doc in docs:
        (root / "eval" / f"{doc['policy']}.json").write_text(json.dumps(doc))
    rounds = [
        {
            "round": k,
            "beta": 1.0 if k == 0 else 0.5**k,
            "labels": n,
            "episodes": 10,
            "takeovers_per_min": 0.0 if k == 0 else 3.0 / k,
            "expert_share": 1.0 if k == 0 else 0.5**k,
            "agreement_on_own": None if k == 0 else agreement_on_expert - 0.1 / k,
            "agreement_on_expert": agreement_on_expert,
            "val_loss": 0.3 / (k + 1),
            "train_samples": n,
        }
        for k, (n, _, _) in enumerate(dagger)
    ]
    if dagger:
        (root / "rounds.json").write_text(json.dumps(rounds))
    if gifs:
        (root / "eval" / "expert_best.gif").write_bytes(GIF)
        (root / "eval" / "dagger_round_2_worst.gif").write_bytes(GIF)
    return root


BC = {800: (0.20, 22.0), 1600: (0.15, 23.0), 2400: (0.10, 23.5)}
GOOD_DAGGER = [(800, 0.20, 22.0), (1600, 0.05, 24.0), (2400, 0.05, 24.5)]
BAD_DAGGER = [(800, 0.20, 22.0), (1600, 0.25, 21.0), (2400, 0.30, 20.0)]


@pytest.fixture(scope="module")
def good(tmp_path_factory) -> Path:
    run_dir = make_run(tmp_path_factory.mktemp("good"), bc=BC, dagger=GOOD_DAGGER)
    write_report(run_dir)
    return run_dir


@pytest.fixture(scope="module")
def bad(tmp_path_factory) -> Path:
    run_dir = make_run(tmp_path_factory.mktemp("bad"), bc=BC, dagger=BAD_DAGGER)
    write_report(run_dir)
    return run_dir


def _section(run_dir: Path, title: str) -> str:
    return (run_dir / "summary.md").read_text().split(f"## {title}\n", 1)[1].split("\n## ", 1)[0]


def _findings(run_dir: Path) -> str:
    return _section(run_dir, "Findings")


def _rate(k: int, n: int = EPISODES) -> str:
    """A rate as the report prints it: with its Wilson interval."""
    lo, hi = wilson_interval(k, n)
    return f"{100 * k / n:.1f}% [{100 * lo:.1f}, {100 * hi:.1f}%]"


def _no_nan(constant: str):
    raise AssertionError(f"metrics.json contains {constant}")


def test_writes_three_files(tmp_path):
    run_dir = make_run(tmp_path, bc=BC, dagger=GOOD_DAGGER)
    paths = write_report(run_dir)
    assert (paths.html, paths.metrics_json, paths.summary_md) == tuple(
        run_dir / f for f in ("report.html", "metrics.json", "summary.md")
    )
    assert all(p.stat().st_size > 0 for p in (paths.html, paths.metrics_json, paths.summary_md))


def test_metrics_json_keys_aliases_and_no_nan(good):
    doc = json.loads((good / "metrics.json").read_text(), parse_constant=_no_nan)
    policies = doc["policies"]
    assert doc["scenario"] == "highway"
    expected = {"expert", "autopilot", "bc", "dagger", "bc_800", "bc_1600", "bc_2400"}
    assert expected | {f"dagger_round_{k}" for k in range(3)} == set(policies)
    summary_keys = {f.name for f in fields(Summary)}
    for entry in policies.values():
        assert summary_keys | {"labels", "ci95"} <= set(entry)
        assert set(entry["ci95"]) == {
            "collision_rate",
            "mean_speed_mps",
            "progress_m",
            "mean_return",
            "min_ttc_s",
        }
    assert policies["bc"] == policies["bc_2400"] and policies["dagger"] == policies["dagger_round_2"]
    assert policies["dagger"]["labels"] == 2400 and policies["expert"]["labels"] is None
    assert policies["autopilot"]["decision_ms_mean"] is None  # null timing passes through as null
    lo, hi = policies["bc"]["ci95"]["mean_speed_mps"]
    assert lo <= policies["bc"]["mean_speed_mps"] <= hi


def test_metrics_json_is_deterministic(good):
    before = (good / "metrics.json").read_text()
    write_report(good)
    assert (good / "metrics.json").read_text() == before


def test_dagger_better_than_bc(good):
    text = _findings(good)
    assert (
        f"DAgger round 2 (2400 labels) has a collision rate of {_rate(1)} vs BC's {_rate(2)} at 2400 labels: "
        "2.0x lower" in text
    )
    assert "does not beat BC" not in text
    only_bc = round(0.05 * EPISODES)  # BC 10% and DAgger 5% of the same seeds, DAgger's a subset of BC's
    p = mcnemar_exact_p(0, only_bc)
    assert (
        f"Paired on the {EPISODES} seeds both drove: only DAgger collided on 0, only BC on {only_bc}; "
        f"exact McNemar p = {p:.3g}: not significant at 5%" in text
    )
    assert "overlap" not in text and "conclusive" not in text


def test_dagger_worse_than_bc_says_so(bad):
    text = _findings(bad)
    assert "DAgger does not beat BC" in text
    assert f"{_rate(6)} vs BC's {_rate(2)} at 2400 labels" in text


def test_bar_met_and_not_met(good, bad):
    assert (
        f"is met at the point estimate: dagger_round_2 collides in {_rate(1)} of 20 episodes at 24.5 m/s"
        in _findings(good)
    )
    bad_text = _findings(bad)
    assert "is NOT met (collision rate 30.0% > 10.0%; speed 20.0 m/s < 22.5 m/s)" in bad_text


def test_bar_uses_floor_of_three_percent(tmp_path):
    run_dir = make_run(tmp_path, bc=BC, dagger=[(800, 0.05, 24.0)], expert=(0.0, 25.0), gifs=False)
    write_report(run_dir)
    assert "<= max(2x expert's, 3%) = 3.0%" in _findings(run_dir)
    assert "is NOT met (collision rate 5.0% > 3.0%)" in _findings(run_dir)


def test_realizability_gap_follows_numbers(good, tmp_path):
    assert "agrees with the expert on 91% of held-out expert states" in _findings(good)
    other = make_run(tmp_path, bc=BC, dagger=GOOD_DAGGER, agreement_on_expert=0.75, gifs=False)
    write_report(other)
    assert "agrees with the expert on 75% of held-out expert states" in _findings(other)
    assert "25% in DAgger round 2 (it agrees with the expert on 75%" in _findings(other)


def test_html_self_contained(good):
    page = (good / "report.html").read_text()
    assert page.count("data:image/png;base64,") == 2  # label-budget figure and rounds figure
    assert page.count("data:image/gif;base64,") == 2
    stripped = re.sub(r"data:image/\w+;base64,[A-Za-z0-9+/=]+", "", page)
    assert "http" not in stripped.lower()
    assert "<script" not in page and "<link" not in page
    assert "Findings" in page and "Realizability gap" in page and "dagger_round_2" in page


def test_missing_optional_pieces(tmp_path):
    """BC only: no rounds.json, no DAgger, no GIFs; findings that need them are left out, not faked."""
    run_dir = make_run(tmp_path, bc=BC, dagger=[], gifs=False)
    paths = write_report(run_dir)
    page = paths.html.read_text()
    assert "data:image/gif" not in page and "No DAgger rounds" in page
    run = load_run(run_dir)
    assert run.dagger is None and run.bc.name == "bc_2400"
    text = " ".join(findings(run))
    assert "DAgger" not in text and "bar" not in text
    assert "BC (bc_2400) collides in 10.0%" in text
    doc = json.loads(paths.metrics_json.read_text(), parse_constant=_no_nan)
    assert "dagger" not in doc["policies"] and doc["policies"]["bc"]["labels"] == 2400


def test_null_decision_times_do_not_break(tmp_path):
    run_dir = make_run(tmp_path, bc=BC, dagger=GOOD_DAGGER, gifs=False)
    doc = json.loads((run_dir / "eval" / "expert.json").read_text())
    doc["summary"]["decision_ms_mean"] = doc["summary"]["decision_ms_p95"] = None
    (run_dir / "eval" / "expert.json").write_text(json.dumps(doc))
    write_report(run_dir)
    assert "decides in" not in _findings(run_dir)
    assert "Decision time" in (run_dir / "report.html").read_text()


def test_decision_time_finding(good):
    assert "The final student (dagger_round_2) decides in 0.200 ms" in _findings(good)
    assert "200.0x faster" in _findings(good)


def test_summary_md_has_table(good):
    table = _section(good, "Policies")
    rows = [line for line in table.splitlines() if line.startswith("| ")]
    assert len(rows) == 2 + 2 + len(BC) + len(GOOD_DAGGER)  # header, rule, expert, autopilot, students
    assert f"| bc_2400 | 2400 | - | 20 | {_rate(2)} |" in table  # networks: not recorded in this folder


def test_equal_collision_rates_do_not_count_as_beating_bc(tmp_path):
    run_dir = make_run(tmp_path, bc=BC, dagger=[(800, 0.2, 22.0), (2400, 0.10, 24.0)], gifs=False)
    write_report(run_dir)
    assert f"{_rate(2)} vs BC's {_rate(2)} at 2400 labels: DAgger does not beat BC here (equal" in _findings(
        run_dir
    )


def test_unequal_budgets_are_named(tmp_path):
    run_dir = make_run(
        tmp_path, bc={1000: (0.2, 22.0)}, dagger=[(800, 0.2, 22.0), (1500, 0.1, 24.0)], gifs=False
    )
    write_report(run_dir)
    text = _findings(run_dir)
    assert (
        f"DAgger round 1 (1500 labels) has a collision rate of {_rate(2)} vs BC's {_rate(4)} at 1000 labels"
        in text
    )
    assert "budgets differ" in text


def test_malformed_rounds_json_is_a_user_error(tmp_path):
    run_dir = make_run(tmp_path, bc=BC, dagger=GOOD_DAGGER, gifs=False)
    (run_dir / "rounds.json").write_text('{"round": 0}')
    with pytest.raises(RunFolderError, match=r"rounds\.json"):
        write_report(run_dir)


def test_missing_run_json_is_a_user_error(tmp_path):
    (tmp_path / "eval").mkdir()
    with pytest.raises(RunFolderError, match=r"run\.json: missing"):
        write_report(tmp_path)


def test_a_near_miss_shows_enough_digits_and_the_nearest_bc_budget(tmp_path):
    run_dir = make_run(
        tmp_path,
        bc={1200: (0.25, 23.0), 10200: (0.10, 22.8)},
        dagger=[(1200, 0.25, 23.0), (10193, 0.0, 23.421)],
        expert=(0.0, 26.027),
        gifs=False,
    )
    write_report(run_dir)
    text = _findings(run_dir)
    assert (
        f"DAgger round 1 (10193 labels) has a collision rate of {_rate(0)} vs BC's {_rate(2)} at 10200 labels "
        "(BC's nearest budget)" in text
    )
    assert "is NOT met (speed 23.421 m/s < 23.424 m/s)" in text and "(89.99% of the expert's speed)" in text


def _timed_alone(run_dir: Path, expert_ms: float, student_ms: float, student: str = "dagger_round_2") -> None:
    doc = {"method": "serial", "seeds": [1000, 1001, 1002], "policies": {
        "expert": {"decision_ms_mean": expert_ms, "decision_ms_p95": 2 * expert_ms, "decisions": 90},
        student: {"decision_ms_mean": student_ms, "decision_ms_p95": 2 * student_ms, "decisions": 90},
    }}  # fmt: skip
    (run_dir / "decision_time.json").write_text(json.dumps(doc))


def test_decision_time_measured_alone_is_what_the_report_says(tmp_path):
    run_dir = make_run(tmp_path, bc=BC, dagger=GOOD_DAGGER, gifs=False)
    _timed_alone(run_dir, 20.0, 0.08)
    paths = write_report(run_dir)
    assert (
        "The final student (dagger_round_2) decides in 0.080 ms on average (p95 0.160 ms) vs the expert's "
        "20.0 ms (p95 40.0 ms): 250.0x faster (each measured alone, serially)." in _findings(run_dir)
    )
    assert "250.0x" in paths.html.read_text() and "1000, 1001, 1002" in paths.html.read_text()
    doc = json.loads(paths.metrics_json.read_text())
    assert doc["decision_time"]["policies"]["expert"]["decision_ms_mean"] == 20.0
    assert doc["policies"]["expert"]["decision_ms_mean"] == 40.0  # the pooled evaluation's, unchanged


def test_decision_time_of_another_student_falls_back_to_the_evaluations(tmp_path):
    run_dir = make_run(tmp_path, bc=BC, dagger=GOOD_DAGGER, gifs=False)
    _timed_alone(run_dir, 20.0, 0.08, student="dagger_round_1")
    write_report(run_dir)
    assert "decides in 0.200 ms" in _findings(run_dir) and "200.0x faster." in _findings(run_dir)


def test_malformed_decision_time_json_is_a_user_error(tmp_path):
    run_dir = make_run(tmp_path, bc=BC, dagger=GOOD_DAGGER, gifs=False)
    (run_dir / "decision_time.json").write_text("[]")
    with pytest.raises(RunFolderError, match=r"decision_time\.json"):
        write_report(run_dir)


def test_error_episodes_have_their_own_column_and_stay_out_of_intervals_and_pairings(tmp_path):
    run_dir = make_run(tmp_path, bc=BC, dagger=GOOD_DAGGER, gifs=False)
    file = run_dir / "eval" / "dagger_round_2.json"
    before = load_run(run_dir).policies["dagger_round_2"].ci95
    doc = json.loads(file.read_text())
    # Two extra episodes the simulator refused: they "collided" nowhere and must not look safe either.
    refused = {"seed": 5000, "collided": False, "offroad": False, "mean_speed_mps": None, "progress_m": None,
               "return": None, "min_ttc_s": None, "steps": 0, "error": "BackendError: no gap"}  # fmt: skip
    doc["episodes"] += [refused, {**refused, "seed": 5001}]
    doc["summary"] |= {"episodes": EPISODES + 2, "errors": 2}
    file.write_text(json.dumps(doc))
    run = load_run(run_dir)
    dagger = run.policies["dagger_round_2"]
    assert 5000 not in dagger.collided_by_seed and len(dagger.collided_by_seed) == EPISODES
    assert dagger.ci95 == before, "the intervals are over the driven episodes only"
    write_report(run_dir)
    md = (run_dir / "summary.md").read_text()
    assert f"| dagger_round_2 | 2400 | - | 22 | {_rate(1)} | {_rate(0)} | 2 |" in md


def test_a_significant_paired_test_is_not_contradicted_by_overlapping_intervals(tmp_path):
    """0 vs 6 of 20: the Wilson intervals overlap, the paired test on the shared seeds is significant."""
    run_dir = make_run(
        tmp_path, bc={2400: (0.30, 23.0)}, dagger=[(800, 0.2, 22.0), (2400, 0.0, 24.0)], gifs=False
    )
    write_report(run_dir)
    assert wilson_interval(0, EPISODES)[1] > wilson_interval(6, EPISODES)[0]  # they do overlap
    text = _findings(run_dir)
    assert (
        f"only DAgger collided on 0, only BC on 6; exact McNemar p = {mcnemar_exact_p(0, 6):.3g}: "
        "DAgger collides less often than BC, significant at 5%." in text
    )
    assert "overlap" not in text and "not conclusive" not in text


def test_the_bar_is_read_on_the_interval_too(good):
    hi = wilson_interval(1, EPISODES)[1]
    assert (
        f"the collision rate is met at the point estimate, but its upper 95% bound is {100 * hi:.1f}%, on the "
        "wrong side of 10.0%: these episodes do not show the bar is met" in _findings(good)
    )


def test_metrics_json_has_the_paired_comparisons(good):
    doc = json.loads((good / "metrics.json").read_text(), parse_constant=_no_nan)
    tests = {(c["a"], c["b"], c["metric"]): c for c in doc["comparisons"]}
    collisions = tests[("dagger_round_2", "bc_2400", "collision_rate")]
    assert (collisions["test"], collisions["n"], collisions["only_a"], collisions["only_b"]) == (
        "exact McNemar", EPISODES, 0, 1)  # fmt: skip
    assert collisions["p_value"] == mcnemar_exact_p(0, 1)
    speed = tests[("dagger_round_2", "bc_2400", "mean_speed_mps")]
    assert speed["test"] == "paired bootstrap" and speed["difference"] == pytest.approx(1.0)
    assert ("bc_2400", "expert", "progress_m") in tests


def test_the_page_fits_any_screen():
    """A viewport tag (phones render at their width, not 980 px), tables that scroll instead of being cut, cells that do not wrap."""
    from drive_il.evaluation.html import html_table, page

    text = page("t", "header", "", [])
    assert "name='viewport'" in text and "white-space:nowrap" in text and "overflow-x:auto" in text
    assert html_table(["a"], [["1"]]).startswith("<div class='scroll'><table>")


@pytest.mark.parametrize("networks", [0, "5", True, 2.5])
def test_a_bad_network_count_is_one_line_naming_the_file_and_the_field(tmp_path, networks):
    run_dir = make_run(tmp_path, bc=BC, dagger=GOOD_DAGGER, gifs=False)
    file = run_dir / "eval" / "dagger_round_2.json"
    file.write_text(json.dumps(json.loads(file.read_text()) | {"networks": networks}))
    with pytest.raises(RunFolderError, match=r"dagger_round_2\.json: networks: expected a positive integer"):
        load_run(run_dir)
    file.write_text(json.dumps(json.loads(file.read_text()) | {"networks": 3}))
    assert load_run(run_dir).policies["dagger_round_2"].networks == 3
