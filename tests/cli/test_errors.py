"""Every user error of issue 13's list gets one line on stderr and exit code 2, before any work or file;
a bug gets one line that points to its saved traceback. Real scenarios, real simulators, in this process
(``main``) except where the test needs a process of its own (a file-size limit, a registered bad policy)."""

from __future__ import annotations

import os
import resource
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from safetensors.numpy import load_file, save_file

from drive_il.cli.main import main
from drive_il.scenarios import load_scenario

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "scenarios"
ENV = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
"""A child process in another folder still imports this checkout's drive_il."""
EVAL = load_scenario("highway").seeds.eval.start
"""The shipped highway scenario's first evaluation seed (it moves with every final measurement)."""


def tiny_doc(**changes) -> dict:
    """The shipped highway scenario at a tiny budget; ``changes`` maps ``section__field`` to a value."""
    doc = yaml.safe_load((SCENARIOS / "highway.yaml").read_text())
    doc["name"] = "tiny"
    doc["road"]["duration_s"] = 3
    doc["student"] = {"epochs": 2, "hidden": [16]}
    doc["dagger"] = {"demo_episodes": 2, "rounds": 1, "episodes_per_round": 2, "eval_episodes": 2}
    for dotted, value in changes.items():
        *path, last = dotted.split("__")
        node = doc
        for part in path:
            node = node[part]
        node[last] = value
    return doc


def write(folder: Path, name: str, doc: dict) -> Path:
    path = folder / name
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.fixture(scope="module")
def made(tmp_path_factory) -> dict[str, Path]:
    """A tiny scenario, two expert demonstrations of it, a student trained on them, and a plain file."""
    root = tmp_path_factory.mktemp("made")
    scenario = write(root, "tiny.yaml", tiny_doc())
    assert main(["collect", str(scenario), "--episodes", "2", "--out", str(root / "demos.mcap")]) == 0
    assert main(["train", "bc", str(root / "demos.mcap"), "--out", str(root / "student")]) == 0
    (root / "afile").write_text("not a folder")
    return {"root": root, "scenario": scenario, "demos": root / "demos.mcap", "student": root / "student",
            "file": root / "afile"}  # fmt: skip


def one_line(capsys, *args: str) -> str:
    """Run the CLI; it must exit 2 with exactly one line on stderr and no traceback. Returns the line."""
    code = main([str(a) for a in args])
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and "Traceback" not in err, (args, code, err)
    return lines[0]


def test_workers_out_of_range(capsys, made, tmp_path):
    s = made["scenario"]
    assert (
        one_line(capsys, "run", s, "--workers", "0", "--out", tmp_path / "r")
        == "--workers: must be at least 1, got 0"
    )
    assert (
        one_line(capsys, "eval", s, "--policy", "autopilot", "--workers", "-5")
        == "--workers: must be at least 1, got -5"
    )
    line = one_line(capsys, "select", made["student"], made["student"], "--demos", made["demos"], "--scenario", s,
                    "--workers", "0", "--out", tmp_path / "sel")  # fmt: skip
    assert line == "--workers: must be at least 1, got 0"
    assert not (tmp_path / "r").exists()


def test_an_out_folder_that_is_a_file(capsys, made):
    s, f = made["scenario"], made["file"]
    expected = f"--out: {f} is a file; give a folder"
    assert one_line(capsys, "run", s, "--out", f) == expected
    assert one_line(capsys, "dagger", s, "--demos", made["demos"], "--out", f) == expected
    assert one_line(capsys, "train", "bc", made["demos"], "--out", f) == expected
    assert f.read_text() == "not a folder"


def test_roll_out_seeds_outside_the_train_range_are_refused_before_anything_runs(capsys, made, tmp_path):
    # train 0-4: the DAgger roll-outs would have started at a negative seed, or on the demonstrations' seeds.
    small = write(tmp_path, "small.yaml", tiny_doc(seeds__train={"start": 0, "count": 3}))
    line = one_line(capsys, "dagger", small, "--demos", made["demos"], "--out", tmp_path / "d")
    assert line == (
        f"{small}: seeds.train: [0, 3) holds 3 seeds, the job needs 4: 2 demonstrations (the demonstration logs), "
        "2 DAgger roll-outs (dagger.rounds x dagger.episodes_per_round)"
    )
    # train 1000-1004 beside eval 0-999: roll-outs on evaluation and demonstration seeds.
    beside = write(tmp_path, "beside.yaml", tiny_doc(seeds={"train": {"start": 1000, "count": 5},
                                                          "eval": {"start": 0, "count": 1000}}))  # fmt: skip
    line = one_line(capsys, "run", beside, "--out", tmp_path / "r")
    assert line.startswith(f"{beside}: seeds.train: [1000, 1005) holds 5 seeds, the job needs 10: ")
    assert not (tmp_path / "d").exists() and not (tmp_path / "r").exists()
    # A demonstration log driven on evaluation seeds is no demonstration.
    eval_demos = tmp_path / "eval-demos.mcap"
    assert (
        main(
            [
                "collect",
                str(made["scenario"]),
                "--episodes",
                "1",
                "--seed",
                "100000",
                "--out",
                str(eval_demos),
            ]
        )
        == 0
    )
    capsys.readouterr()
    line = one_line(capsys, "dagger", made["scenario"], "--demos", eval_demos, "--out", tmp_path / "d")
    assert (
        "demonstrations (the demonstration logs) use seeds 100000 to 100000, outside train [0, 10000)" in line
    )


def test_budgets_that_do_not_fit_are_named_by_scenarios_check(capsys, tmp_path):
    small = write(tmp_path, "small.yaml", tiny_doc(seeds__train={"start": 0, "count": 5}))
    line = one_line(capsys, "scenarios", "check", small)
    assert line.startswith(f"{small}: seeds.train: [0, 5) holds 5 seeds, the job needs 10: 4 demonstrations")


@pytest.mark.parametrize(
    "changes, expected",
    [
        (
            {"student__device": "banana"},
            "student.device: 'banana' is not a torch device: cpu, cuda, cuda:N or mps",
        ),
        ({"student__seed": 2**70}, "student.seed: Input should be less than or equal to 4294967295"),
        (
            {"seeds__eval": {"start": 10**30, "count": 10}},
            "seeds.eval.start: Input should be less than or equal to 4294967295",
        ),
        (
            {"seeds__validation": {"start": 5, "count": 10}},
            "seeds: train seeds [0, 10000) overlap validation seeds [5, 15)",
        ),
        (
            {"expert": {"collision_margin_m": [-1.0, 0.3]}},
            "expert.collision_margin_m.0: Input should be greater than or equal to 0",
        ),
    ],
)
def test_settings_no_job_can_run_with_are_refused_when_the_scenario_loads(
    capsys, tmp_path, changes, expected
):
    path = write(tmp_path, "s.yaml", tiny_doc(**changes))
    assert one_line(capsys, "scenarios", "check", path) == f"{path}: {expected}"


def test_seeds_beyond_what_the_simulators_take(capsys, made):
    line = one_line(capsys, "eval", made["scenario"], "--policy", "autopilot", "--seed", str(10**23))
    assert line == f"--seed: {10**23} + 20 episodes runs past the largest seed 4294967295"
    assert (
        one_line(capsys, "collect", made["scenario"], "--seed", "-1", "--out", "x.mcap")
        == "--seed: must be at least 0, got -1"
    )


@pytest.mark.parametrize(
    "change, expected",
    [
        (lambda t: t | {"norm.mean": np.zeros(3, np.float32)}, "norm.mean has shape (3,), the sensor gives"),
        (
            lambda t: {k: v.astype(np.int64) for k, v in t.items()},
            "norm.mean is int64, drive-il students are float32",
        ),
    ],
)
def test_a_student_whose_weights_cannot_drive(capsys, made, tmp_path, change, expected):
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "card.json").write_bytes((made["student"] / "card.json").read_bytes())
    save_file(
        change(load_file(str(made["student"] / "weights.safetensors"))), str(broken / "weights.safetensors")
    )
    line = one_line(capsys, "eval", made["scenario"], "--policy", broken, "--episodes", "1")
    assert line.startswith(f"{broken / 'weights.safetensors'}: {expected}")


@pytest.mark.parametrize(
    "args, expected",
    [
        (("sumo-highway", "--horizons", "2,3", "--labels", "10"), "backend: experiment horizon needs a highway-env scenario"),
        (("highway", "--rounds", "0"), "--rounds: must be at least 1, got 0"),
        (("highway", "--horizons", "40000,10", "--labels", "100000"),
         "--horizons: H=40000: road.duration_s: Input should be less than or equal to 3600"),
        (("highway", "--eval-episodes", "2000"), f"seeds.eval: [{EVAL}, {EVAL + 600}) holds 600 seeds, the job needs 2000"),
    ],
)  # fmt: skip
def test_horizon_options_the_experiment_cannot_run_with(capsys, tmp_path, args, expected):
    line = one_line(capsys, "experiment", "horizon", *args, "--out", tmp_path / "h")
    assert expected in line and not (tmp_path / "h").exists()


def test_a_scenario_whose_every_episode_the_simulator_refuses_stops_with_one_line(
    capsys, sumo_scenario_file, tmp_path
):
    path = sumo_scenario_file()
    routes = tmp_path / "road.rou.xml"
    routes.write_text(routes.read_text().replace('edges="AB BC"', 'edges="AB NOPE"'))
    line = one_line(
        capsys, "collect", path, "--episodes", "5", "--policy", "autopilot", "--out", tmp_path / "x.mcap"
    )
    assert line == (
        f"{path}: max_consecutive_errors: stopped after 3 error episodes in a row (seeds 0 to 2); "
        "the last: BackendError: libsumo: Error: The edge 'NOPE' within the route 'main' is not known."
    )


def test_permission_denied_is_one_line_with_its_path(capsys, made):
    if not Path("/sys").is_dir():
        pytest.skip("needs /sys, where not even root may create files")
    line = one_line(capsys, "collect", made["scenario"], "--episodes", "1", "--out", "/sys/x.mcap")
    assert line.startswith("/sys/x.mcap: ") and "Permission denied" in line
    line = one_line(capsys, "train", "bc", made["demos"], "--out", "/sys/student")
    assert line.startswith("/sys/student: ")


def _limited(args: list[str], *, max_bytes: int, cwd: Path) -> subprocess.CompletedProcess:
    """The CLI in a process that may write no file beyond ``max_bytes``: a disk that fills up mid-write."""

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (max_bytes, max_bytes))

    return subprocess.run([sys.executable, "-m", "drive_il.cli.main", *map(str, args)], capture_output=True,
                          text=True, timeout=300, cwd=cwd, env=ENV, preexec_fn=limit)  # fmt: skip


def test_a_disk_that_fills_up_during_collect_or_train_is_one_line(made, tmp_path):
    wide = write(tmp_path, "wide.yaml", tiny_doc(student__hidden=[256, 256]))
    cases = [
        (
            ["collect", made["scenario"], "--episodes", "4", "--out", tmp_path / "big.mcap"],
            tmp_path / "big.mcap",
        ),
        (["train", "bc", made["demos"], "--scenario", wide, "--out", tmp_path / "s"], tmp_path / "s"),
    ]
    for args, written in cases:
        result = _limited(args, max_bytes=48_000, cwd=tmp_path)
        lines = result.stderr.strip().splitlines()
        assert result.returncode == 2 and len(lines) == 1 and "Traceback" not in result.stderr, result.stderr
        assert lines[0].startswith(str(written)) and "File too large" in lines[0], lines[0]


BAD_POLICY = """
import sys
from drive_il.cli.main import main
from drive_il.policies import registry

class Bug(registry.Autopilot):
    def choose(self, observation):
        return 1 / 0

registry._BUILTIN["bug"] = lambda scenario: Bug()
sys.exit(main(sys.argv[1:]))
"""


def test_a_bug_stops_the_job_with_one_line_pointing_to_its_saved_traceback(tmp_path):
    result = subprocess.run([sys.executable, "-c", BAD_POLICY, "eval", "highway", "--policy", "bug", "--episodes", "2"],
                            capture_output=True, text=True, timeout=300, cwd=tmp_path, env=ENV)  # fmt: skip
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 1 and len(lines) == 1 and "Traceback" not in result.stderr, result.stderr
    assert lines[0].startswith(
        "internal error (a bug in drive-il): ZeroDivisionError: division by zero; traceback in "
    )
    saved = tmp_path / lines[0].rsplit("traceback in ", 1)[1]
    assert saved.parent == tmp_path / "logs" and saved.name.startswith("traceback-")
    text = saved.read_text()
    assert (
        "Traceback (most recent call last)" in text
        and "in choose\nZeroDivisionError: division by zero" in text
    )
