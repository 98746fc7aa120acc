"""benchmarks/job_seeds.py: the main job once per network seed, pooled, on real tiny runs."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from drive_il.evaluation.metrics import mcnemar_exact_p
from drive_il.evaluation.run_folder import load_evaluation, load_run
from drive_il.learning.pipeline import run_job
from drive_il.scenarios import load_scenario

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "job_seeds.py"
EVAL = load_scenario("highway").seeds.eval.start
"""The shipped highway scenario's first evaluation seed: it moves with every final measurement."""


def tiny() -> dict:
    """The highway scenario with 2-second episodes, a tiny student and the smallest job, as a document."""
    doc = load_scenario("highway").model_dump(mode="json")
    doc["road"]["duration_s"] = 2
    doc["student"] |= {"epochs": 1, "hidden": [8]}
    doc["dagger"] |= {"demo_episodes": 1, "rounds": 1, "episodes_per_round": 1, "eval_episodes": 2,
                      "final_eval_episodes": 6}  # fmt: skip
    return doc


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Two main jobs that differ only in ``student.seed``: other round students, other labels."""
    base, doc, out = load_scenario("highway"), tiny(), tmp_path_factory.mktemp("job_seeds")
    folders = {}
    for seed in (0, 1):
        doc["student"]["seed"] = seed
        folders[seed] = run_job(base.model_validate(doc), out / f"seed_{seed}", on_event=lambda message: None)
    return {seed: load_run(folder) for seed, folder in folders.items()}


def test_the_script_runs_the_job_per_seed_and_resumes(tmp_path):
    scenario = tmp_path / "tiny.yaml"
    scenario.write_text(yaml.safe_dump(tiny() | {"name": "tiny"}))
    command = [sys.executable, str(SCRIPT), str(scenario), "--seeds", "3", "--out", str(tmp_path / "out"),
               "--workers", "1"]  # fmt: skip
    first = subprocess.run(command, capture_output=True, text=True)
    assert first.returncode == 0, first.stderr
    assert load_run(tmp_path / "out" / "seed_3").dagger is not None
    assert "network seed 3: DAgger " in first.stdout and "pooled over 1 runs" in first.stdout
    again = subprocess.run([*command, "--resume"], capture_output=True, text=True)
    assert again.returncode == 0 and again.stdout.splitlines()[-4:] == first.stdout.splitlines()[-4:]
    itself = subprocess.run(
        [*command, "--resume", "--against", str(tmp_path / "out")], capture_output=True, text=True
    )
    assert itself.returncode == 0, itself.stderr
    assert itself.stdout.splitlines()[-6:-2] == first.stdout.splitlines()[-4:]
    k = sum(load_run(tmp_path / "out" / "seed_3").dagger.collided_by_seed.values())
    assert itself.stdout.splitlines()[-1].startswith(f"against {tmp_path / 'out'}, pooled over 1 runs, n = 6: DAgger {k} vs "
                                              f"{k} collisions, only this crashed on 0, only that on 0, McNemar p = 1.0000; speed ")  # fmt: skip
    assert all("+0.00 [+0.00, +0.00]" in line for line in itself.stdout.splitlines()[-2:])


def test_more_drives_both_settings_students_into_out_each_under_its_own_key(tmp_path, benchmark_script):
    """Two settings (another network width, the same world): --more keeps every drive in this OUT."""
    files = {}
    for name, hidden in (("a", [8]), ("b", [16])):
        doc = tiny() | {"name": f"tiny-{name}"}
        doc["student"]["hidden"] = hidden
        files[name] = tmp_path / f"{name}.yaml"
        files[name].write_text(yaml.safe_dump(doc))
        done = subprocess.run([sys.executable, str(SCRIPT), str(files[name]), "--seeds", "3", "--out",
                               str(tmp_path / name), "--workers", "1"], capture_output=True, text=True)  # fmt: skip
        assert done.returncode == 0, done.stderr
    command = [sys.executable, str(SCRIPT), str(files["a"]), "--seeds", "3", "--out", str(tmp_path / "a"),
               "--workers", "1", "--resume", "--against", str(tmp_path / "b"), "--more", "300000:4"]  # fmt: skip
    more = subprocess.run(command, capture_output=True, text=True)
    assert more.returncode == 0, more.stderr
    assert not list((tmp_path / "b").rglob("more")), "nothing is written into the other setting's folder"
    scenario = load_scenario(str(files["a"]))
    with benchmark_script("job_seeds") as module:
        block = module.more_block("300000:4")
        path = {name: module.more_path(tmp_path / "a", block, scenario, "dagger_round_1",
                                       module.folder_digest(tmp_path / name / "seed_3" / "policy_1"))
                for name in ("a", "b")}  # fmt: skip
        expert_path = module.more_path(
            tmp_path / "a", block, scenario, "expert", module.the_expert(scenario).identity
        )
    assert path["a"] != path["b"]
    assert sorted(p.name for p in path["a"].parent.iterdir()) == sorted([path["a"].name, path["b"].name,
                                                                         expert_path.name])  # fmt: skip
    driven = {name: load_evaluation(path[name]) for name in path}
    expert = load_evaluation(expert_path)
    assert all(
        sorted(d.collided_by_seed) == [300000, 300001, 300002, 300003] for d in (*driven.values(), expert)
    )
    m = {name: sum(d.collided_by_seed.values()) for name, d in driven.items()}
    speed = sum(driven["a"].speed_by_seed().values()) / 4
    share = speed / (sum(expert.speed_by_seed().values()) / 4)
    assert f"network seed 3, seeds 300000-300003: DAgger {m['a']}/4 collisions [" in more.stdout
    assert f"{speed:.2f} m/s ({share:.1%} of the expert's)" in more.stdout
    assert (
        f"against {tmp_path / 'b'}/seed_3, seeds 300000-300003: DAgger {m['b']}/4 collisions" in more.stdout
    )
    k = {
        name: sum(load_run(tmp_path / name / "seed_3").dagger.collided_by_seed.values())
        for name in ("a", "b")
    }
    assert (
        f"pooled over 1 runs, n = 10: DAgger {k['a'] + m['a']} vs {k['b'] + m['b']} collisions" in more.stdout
    )

    doc = json.loads(path["a"].read_text())  # read back, not driven again: a changed record shows
    doc["episodes"][0]["collided"] = not doc["episodes"][0]["collided"]
    path["a"].write_text(json.dumps(doc))
    changed = m["a"] + (1 if doc["episodes"][0]["collided"] else -1)
    again = subprocess.run(command, capture_output=True, text=True)
    assert again.returncode == 0 and f"seeds 300000-300003: DAgger {changed}/4 collisions" in again.stdout


def test_against_a_folder_without_the_seeds_run_is_one_line_before_any_job(tmp_path):
    done = subprocess.run(
        [sys.executable, str(SCRIPT), "highway", "--seeds", "0", "--out", str(tmp_path / "out"),
         "--against", str(tmp_path)],
        capture_output=True, text=True,
    )  # fmt: skip
    assert done.returncode == 2 and done.stderr.count("\n") == 1
    assert f"--against {tmp_path}: no run seed_0" in done.stderr
    assert not (tmp_path / "out").exists(), "refused before running a job"


def test_each_run_is_paired_with_the_other_settings_run_of_its_own_seed(runs, benchmark_script):
    swapped = {0: runs[1], 1: runs[0]}
    with benchmark_script("job_seeds") as module:
        lines = module.against({k: module.Driven.of(r.dagger) for k, r in runs.items()},
                               {k: module.Driven.of(r.dagger) for k, r in swapped.items()}, "other")  # fmt: skip
    assert [line.split(",")[0] for line in lines] == ["against other/seed_0", "against other/seed_1",
                                                      "against other"]  # fmt: skip
    discordant = []
    for seed, line in zip((0, 1), lines, strict=False):
        a, b = runs[seed].dagger.collided_by_seed, swapped[seed].dagger.collided_by_seed
        only_a, only_b = sum(a[s] and not b[s] for s in a), sum(b[s] and not a[s] for s in a)
        discordant.append((only_a, only_b))
        assert (
            f"DAgger {sum(a.values())} vs {sum(b.values())} collisions, only this crashed on {only_a}, "
            in line
        )
        speed_a, speed_b = (sum(r.dagger.speed_by_seed().values()) / 6 for r in (runs[seed], swapped[seed]))
        assert f"{speed_a:.2f}" != f"{speed_b:.2f}", (
            "the two runs' students drive apart, so a pairing can be wrong"
        )
        assert f"speed {speed_a:.2f} vs {speed_b:.2f} m/s, {speed_a - speed_b:+.2f} [" in line
    only_a, only_b = (sum(d[0] for d in discordant), sum(d[1] for d in discordant))
    assert (
        "n = 12: DAgger" in lines[-1]
        and f"only this crashed on {only_a}, only that on {only_b}," in lines[-1]
    )
    assert f"McNemar p = {mcnemar_exact_p(only_a, only_b):.4f}; speed " in lines[-1]
    pooled_a, pooled_b = (sum(sum(r.dagger.speed_by_seed().values()) for r in side.values()) / 12
                          for side in (runs, swapped))  # fmt: skip
    assert f"speed {pooled_a:.2f} vs {pooled_b:.2f} m/s, {pooled_a - pooled_b:+.2f} [" in lines[-1]


def test_each_run_and_the_pool_are_counted_from_the_runs_own_evaluations(runs, benchmark_script):
    with benchmark_script("job_seeds") as module:
        lines = module.summary(runs)
    assert [line.split(":")[0] for line in lines[:2]] == ["network seed 0", "network seed 1"]
    dagger = [e.collided for r in runs.values() for e in r.dagger.driven]
    bc = [e.collided for r in runs.values() for e in r.bc.driven]
    assert f"pooled: DAgger {sum(dagger)}/{len(dagger)} collisions" in lines[-3]
    assert f"pooled: BC {sum(bc)}/{len(bc)} collisions" in lines[-2]
    pairs = [(r.dagger.collided_by_seed[s], r.bc.collided_by_seed[s]) for r in runs.values()
             for s in r.dagger.collided_by_seed]  # fmt: skip
    only_dagger, only_bc = sum(d and not b for d, b in pairs), sum(b and not d for d, b in pairs)
    assert lines[-1] == (f"pooled, n = {len(pairs)}: only DAgger crashed on {only_dagger}, only BC on {only_bc}, "
                         f"McNemar p = {mcnemar_exact_p(only_dagger, only_bc):.4f}")  # fmt: skip
    assert len(pairs) == 12, "6 final episodes in each of two runs"


@pytest.mark.parametrize(
    ("scenario", "arguments", "message"),
    [
        ("highway", ["--seeds", "0,x"], "expected comma-separated integers"),
        ("highway", ["--seeds", "1,1"], "expected distinct seeds"),
        ("highway", ["--seeds", "-1"], "none negative"),
        ("highway", ["--more", "300000"], "--more '300000': expected START:COUNT, two integers"),
        (
            "highway",
            ["--more", "300000:0"],
            "--more '300000:0': count: Input should be greater than or equal to 1",
        ),
        ("highway", ["--more", "4294967290:10"], "--more '4294967290:10': range: Value error, [4294967290, "),
        ("highway", ["--more", "9990:20"], "--more 9990:20: overlaps the training seeds [0, 10000)"),
        (
            "highway",
            ["--more", f"{EVAL + 100}:4"],
            f"--more {EVAL + 100}:4: overlaps the report's seeds [{EVAL}, {EVAL + 200})",
        ),
        # merge sets no final_eval_episodes: its report drives eval_episodes seeds
        ("merge", ["--more", "100010:4"], "--more 100010:4: overlaps the report's seeds [100000, 100050)"),
    ],
)
def test_bad_arguments_are_one_line_before_any_job(tmp_path, scenario, arguments, message):
    seeds = [] if arguments[0] == "--seeds" else ["--seeds", "0"]
    done = subprocess.run(
        [sys.executable, str(SCRIPT), scenario, *seeds, *arguments, "--out", str(tmp_path / "out")],
        capture_output=True, text=True,
    )  # fmt: skip
    assert done.returncode == 2 and message in done.stderr and done.stderr.count("\n") == 1, done.stderr
    assert not (tmp_path / "out").exists(), "refused before running a job"


def test_a_bad_scenario_is_one_line(tmp_path):
    done = subprocess.run(
        [sys.executable, str(SCRIPT), str(tmp_path / "nope.yaml"), "--seeds", "0", "--out", str(tmp_path)],
        capture_output=True, text=True,
    )  # fmt: skip
    assert done.returncode == 2 and "nope.yaml" in done.stderr and "Traceback" not in done.stderr
