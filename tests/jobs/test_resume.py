"""A real small job, SIGKILLed mid-round and resumed, ends as an uninterrupted one; occupied folders are refused."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> Path:
    """The default scenario cut to 6-second episodes and a budget of 3 demonstrations + 2 rounds of 2."""
    doc = yaml.safe_load((SCENARIOS / "highway.yaml").read_text())
    doc["name"] = "tiny"
    doc["road"]["duration_s"] = 6
    doc["dagger"].update(
        demo_episodes=3, rounds=2, episodes_per_round=2, eval_episodes=3, final_eval_episodes=6
    )
    path = tmp_path_factory.mktemp("scenario") / "tiny.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def run(scenario: Path, out: Path, *flags: str) -> subprocess.Popen:
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "drive_il.cli.main",
            "run",
            str(scenario),
            "--out",
            str(out),
            "--workers",
            "1",
            *flags,
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def finished(process: subprocess.Popen) -> tuple[int, str, str]:
    out, err = process.communicate(timeout=600)
    return process.returncode, out, err


def steps(out: Path) -> set[str]:
    try:
        return set(json.loads((out / "job.json").read_text())["steps"])
    except (OSError, ValueError, KeyError):
        return set()


def timeless(doc):
    """A metrics document without what measures this machine's speed (decision times, expert seconds)."""
    if isinstance(doc, dict):
        timed = ("decision_time", "expert_s")
        return {k: timeless(v) for k, v in doc.items() if "decision_ms" not in k and k not in timed}
    if isinstance(doc, list):
        return [timeless(v) for v in doc]
    return doc


def test_a_killed_run_resumes_to_the_figures_of_an_uninterrupted_one(tiny: Path, tmp_path: Path):
    whole = tmp_path / "whole"
    code, _, err = finished(run(tiny, whole))
    assert code == 0, err

    cut = tmp_path / "cut"
    victim = run(tiny, cut)
    deadline = time.monotonic() + 300
    while "dagger_round_1" not in steps(cut):  # round 2 is under way from here on
        assert victim.poll() is None, victim.communicate()
        assert time.monotonic() < deadline
        time.sleep(0.05)
    victim.send_signal(signal.SIGKILL)
    victim.wait()
    done_before = steps(cut)
    assert "eval_expert" not in done_before, "the job was killed before it finished"

    code, _, err = finished(run(tiny, cut))
    assert code == 2 and "exists and is not empty" in err and "Traceback" not in err, err

    code, out, err = finished(run(tiny, cut, "--resume"))
    assert code == 0, err
    assert f"{len(done_before)} finished steps are reused" in out
    for name in ("metrics.json", "rounds.json"):
        assert timeless(json.loads((cut / name).read_text())) == timeless(
            json.loads((whole / name).read_text())
        )
    assert not (cut / ".drive-il.lock").exists(), "the lock is released"


def test_a_folder_in_use_is_refused_and_a_dead_owners_lock_is_taken_over(tiny: Path, tmp_path: Path):
    out = tmp_path / "busy"
    out.mkdir()
    (out / ".drive-il.lock").write_text(json.dumps({"pid": os.getppid(), "host": os.uname().nodename}))
    code, _, err = finished(run(tiny, out, "--resume"))
    assert code == 2 and f"in use by another job (process {os.getppid()})" in err, err

    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    (out / ".drive-il.lock").write_text(json.dumps({"pid": dead.pid, "host": os.uname().nodename}))
    victim = run(tiny, out, "--resume")
    deadline = time.monotonic() + 300
    while "demonstrations" not in steps(out):
        assert victim.poll() is None, victim.communicate()
        assert time.monotonic() < deadline
        time.sleep(0.05)
    victim.send_signal(signal.SIGKILL)
    victim.wait()


def test_an_existing_file_is_refused_as_out(tiny: Path, tmp_path: Path):
    target = tmp_path / "a-file"
    target.write_text("mine\n")
    code, _, err = finished(run(tiny, target))
    assert code == 2 and err.strip() == f"--out: {target} is a file; give a folder", err
    assert target.read_text() == "mine\n"
