"""The CLI as a user meets it: real processes, exit codes, one-line errors, no tracebacks."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def drive_il(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "drive_il.cli.main", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=600,
    )


def test_scenarios_list_shows_every_shipped_scenario():
    result = drive_il("scenarios", "list")
    assert result.returncode == 0, result.stderr
    for name in ("highway", "highway-dense", "merge", "roundabout"):
        assert any(line.split()[0] == name for line in result.stdout.splitlines())


def test_scenarios_check_accepts_every_shipped_file():
    result = drive_il("scenarios", "check", *map(str, sorted(SCENARIOS.glob("*.yaml"))))
    assert result.returncode == 0, result.stderr
    assert result.stdout.count(": ok") == len(list(SCENARIOS.glob("*.yaml")))


def _broken(tmp_path: Path) -> dict[str, tuple[str, str]]:
    """file name -> (content, expected stderr line)."""
    good = yaml.safe_load((SCENARIOS / "highway.yaml").read_text())

    def dump(**changes) -> str:
        doc = yaml.safe_load(yaml.safe_dump(good))
        for dotted, value in changes.items():
            *path, last = dotted.split("__")
            node = doc
            for part in path:
                node = node[part]
            node[last] = value
        return yaml.safe_dump(doc)

    return {
        "empty.yaml": ("", "file is empty"),
        "not-yaml.yaml": ("road: [1, 2\nname: x\n", "invalid YAML: line 2"),
        "backend.yaml": (dump(backend="carla"), "backend: 'carla' is not one of: 'highway'"),
        "unknown-key.yaml": (dump(road__lane=3), "road.lane: unknown key (did you mean 'lanes'?)"),
        "wrong-type.yaml": (dump(road__vehicles="many"), "road.vehicles: Input should be a valid integer"),
        "negative.yaml": (dump(road__duration_s=-1), "road.duration_s: Input should be greater than 0"),
        "overlap.yaml": (dump(seeds__eval={"start": 0, "count": 5}), "seeds: train seeds [0, 10000) overlap"),
    }


def test_each_broken_file_gets_its_one_line_and_exit_2(tmp_path: Path):
    for name, (content, expected) in _broken(tmp_path).items():
        path = tmp_path / name
        path.write_text(content)
        result = drive_il("scenarios", "check", str(path))
        assert result.returncode == 2, (name, result.stdout, result.stderr)
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1, (name, result.stderr)
        assert lines[0].startswith(f"{path}: ") and expected in lines[0], (name, lines[0])
        assert "Traceback" not in result.stderr


def test_missing_file_path(tmp_path: Path):
    missing = tmp_path / "nope.yaml"
    result = drive_il("scenarios", "check", str(missing))
    assert result.returncode == 2
    assert result.stderr.strip().startswith(f"{missing}: no such file or shipped scenario")
    result = drive_il("eval", str(missing), "--policy", "autopilot", "--episodes", "1")
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert result.stderr.strip().startswith(f"{missing}: no such file or shipped scenario")


def test_check_accepts_shipped_names():
    result = drive_il("scenarios", "check", "highway")
    assert result.returncode == 0 and result.stdout.startswith("highway: ok")


def test_unknown_policy_is_a_user_error():
    result = drive_il("eval", "highway", "--policy", "autopilt", "--episodes", "1")
    assert result.returncode == 2
    assert result.stderr.strip() == (
        "--policy: unknown policy 'autopilt' (did you mean 'autopilot'?); available: autopilot, expert, "
        "expert-on-sensor, lookahead, or a student folder, or module:function"
    )


def test_eval_autopilot_writes_json(tmp_path: Path):
    out = tmp_path / "out" / "metrics.json"
    result = drive_il("eval", "highway", "--policy", "autopilot", "--episodes", "2", "--seed", "7",
                      "--json", str(out))  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert "autopilot" in result.stdout
    report = json.loads(out.read_text())
    for key in ("scenario", "policy", "episodes", "collision_rate", "offroad_rate", "mean_speed_mps",
                "progress_m", "mean_return", "decision_ms_mean", "decision_ms_p95"):  # fmt: skip
        assert key in report
    assert report["scenario"] == "highway" and report["policy"] == "autopilot" and report["episodes"] == 2
    assert report["seeds"] == [7, 8]
    assert 5.0 < report["mean_speed_mps"] < 40.0
    assert report["progress_m"] > 50.0
    rows = report["per_episode"]
    assert [row["seed"] for row in rows] == [7, 8] and all(row["error"] == "" for row in rows)
    assert sum(row["mean_speed_mps"] for row in rows) / 2 == pytest.approx(report["mean_speed_mps"])
    assert sum(row["collided"] for row in rows) / 2 == report["collision_rate"]


@pytest.mark.parametrize("episodes", ["0", "-3"])
def test_bad_episode_count(episodes: str):
    result = drive_il("eval", "highway", "--policy", "autopilot", "--episodes", episodes)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert "--episodes" in result.stderr


@pytest.mark.parametrize(
    "args, expected",
    [
        (["train", "bc", "missing.mcap", "--out", "x"], "missing.mcap: no such file"),
        (["replay", "pyproject.toml"], "pyproject.toml: not an MCAP file"),
        (["logs", "info", "README.md"], "README.md: not an MCAP file"),
        (["eval", "highway", "--policy", "tests", "--episodes", "1"], "tests: not a student folder"),
        (["report", "tests"], "tests"),
    ],
)
def test_learning_and_log_commands_report_user_errors_in_one_line(args, expected):
    result = drive_il(*args, cwd=SCENARIOS.parent)
    assert result.returncode == 2, result.stderr
    assert expected in result.stderr and "Traceback" not in result.stderr


def test_collect_train_dagger_eval_chain(tmp_path: Path):
    """The commands a user strings together, each a real process, at a tiny budget."""
    doc = yaml.safe_load((SCENARIOS / "highway.yaml").read_text())
    doc["name"] = "tiny"
    doc["road"]["duration_s"] = 6
    doc["student"] = {"epochs": 3, "hidden": [16], "sensor_draws": 2}
    scenario = tmp_path / "tiny.yaml"
    scenario.write_text(yaml.safe_dump(doc))
    demos, bc, run = tmp_path / "demos.mcap", tmp_path / "bc", tmp_path / "dagger"
    steps = [
        ("collect", str(scenario), "--episodes", "2", "--out", str(demos)),
        ("train", "bc", str(demos), "--out", str(bc)),
        (
            "dagger",
            str(scenario),
            "--demos",
            str(demos),
            "--rounds",
            "1",
            "--episodes-per-round",
            "1",
            "--out",
            str(run),
        ),
        ("eval", str(scenario), "--policy", str(run / "policy_1"), "--episodes", "1", "--seed", "3"),
        ("eval", str(scenario), "--policy", str(bc), "--episodes", "1", "--seed", "3"),
    ]
    for args in steps:
        result = drive_il(*args)
        assert result.returncode == 0, (args, result.stderr)
    assert json.loads((run / "rounds.json").read_text())[1]["labels"] > 0
    training = json.loads((bc / "card.json").read_text())["training"]  # train bc read the log's scenario
    assert training["sensor_draws"] == 2 and (training["samples"] + training["validation_samples"]) % 2 == 0


def test_bad_arguments_are_refused_before_any_file_is_touched(tmp_path: Path):
    keep = tmp_path / "keep.mcap"
    keep.write_bytes(b"precious")
    result = drive_il("collect", "highway", "--episodes", "1", "--seed", "-1", "--out", str(keep))
    assert result.returncode == 2 and result.stderr.strip() == "--seed: must be at least 0, got -1"
    assert keep.read_bytes() == b"precious"
    result = drive_il(
        "dagger", "highway", "--demos", str(keep), "--rounds", "0", "--out", str(tmp_path / "d")
    )
    assert result.returncode == 2 and result.stderr.strip().startswith("--rounds: ")


@pytest.mark.parametrize(
    "options, expected",
    [
        (
            ("--executor", "ray", "--address", "127.0.0.1:1"),
            "--address 127.0.0.1:1: no Ray cluster answers there",
        ),
        (("--executor", "ray", "--address", "nowhere"), "--address nowhere: expected auto, HOST:PORT"),
        (("--address", "auto"), "--address: only with --executor ray"),
        (("--workers", "0"), "--workers: must be at least 1, got 0"),
    ],
)
def test_executor_mistakes_are_one_line(options, expected):
    result = drive_il("eval", "highway", "--policy", "expert", "--episodes", "1", *options)
    assert result.returncode == 2, result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and result.stderr.startswith(expected)


def test_ray_missing_is_one_line(tmp_path: Path):
    # A real process in which ``import ray`` fails, as it does where the ray extra is not installed.
    code = "import sys; sys.modules['ray'] = None; from drive_il.cli.main import main; sys.exit(main(sys.argv[1:]))"
    args = ("collect", "highway", "--episodes", "1", "--executor", "ray", "--out", str(tmp_path / "x.mcap"))
    result = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=120)
    assert result.returncode == 2 and result.stderr.strip().startswith("--executor ray: Ray is not installed")
    assert len(result.stderr.strip().splitlines()) == 1 and not (tmp_path / "x.mcap").exists()
