"""benchmarks/pair_runs.py: two evaluation files paired by seed, and its one-line refusals."""

import json
import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "pair_runs.py"


def evaluation(path: Path, crashed: set[int], speed: float) -> Path:
    """An ``eval/<policy>.json`` as ``drive-il run`` writes it (the fields the script reads)."""
    episodes = [{"seed": s, "collided": s in crashed} for s in range(10)]
    path.write_text(json.dumps({"policy": "p", "episodes": episodes, "summary": {"mean_speed_mps": speed}}))
    return path


def run(*args: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), *map(str, args)], capture_output=True, text=True)


def test_two_evaluations_are_paired_seed_by_seed(tmp_path):
    a, b = evaluation(tmp_path / "a.json", {1, 2}, 24.0), evaluation(tmp_path / "b.json", {2, 3, 4}, 23.5)
    done = run(a, b)
    assert done.returncode == 0
    assert "2/10 collisions [5.7, 51.0], 24.00 m/s" in done.stdout
    assert "only the first crashed on 1, only the second on 2" in done.stdout


def test_a_run_folder_or_another_file_is_one_line(tmp_path):
    (tmp_path / "run" / "eval").mkdir(parents=True)
    good = evaluation(tmp_path / "a.json", set(), 24.0)
    folder = run(tmp_path / "run", good)
    assert folder.returncode == 2 and folder.stderr.count("\n") == 1
    assert "a folder; give an evaluation file, eval/<policy>.json (for example" in folder.stderr
    (tmp_path / "job.json").write_text("{}")
    other = run(good, tmp_path / "job.json")
    assert other.returncode == 2 and "job.json: not an evaluation file of drive-il run" in other.stderr
    assert "Traceback" not in other.stderr


def test_two_files_of_drive_il_eval_are_paired_too(tmp_path):
    """Any two policies on the same seeds: the files of ``drive-il eval --json``, real episodes."""
    files = []
    for policy in ("autopilot", "expert"):
        files.append(tmp_path / f"{policy}.json")
        done = subprocess.run([sys.executable, "-m", "drive_il.cli.main", "eval", "highway", "--policy", policy,
                               "--seed", "200000", "--episodes", "2", "--json", str(files[-1])],
                              capture_output=True, text=True)  # fmt: skip
        assert done.returncode == 0, done.stderr
    speeds = [json.loads(f.read_text())["mean_speed_mps"] for f in files]
    done = run(*files)
    assert done.returncode == 0, done.stderr
    assert f"0/2 collisions [0.0, 65.8], {speeds[0]:.2f} m/s" in done.stdout, (
        "the autopilot does not crash here"
    )
    assert f"{speeds[1]:.2f} m/s" in done.stdout and speeds[0] != speeds[1]
    assert "n = 2: only the first crashed on 0" in done.stdout
