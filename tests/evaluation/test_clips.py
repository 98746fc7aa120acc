"""The report's episode clips: which episodes (documented rules, on synthetic rows) and how the report shows them."""

from __future__ import annotations

import base64
import json
from pathlib import Path

import pytest
from test_run_report import BC, GIF, GOOD_DAGGER, make_run

from drive_il.evaluation.run_folder import ClipKind, Episode
from drive_il.evaluation.run_report import RunFolderError, load_run, write_report
from drive_il.learning.clips import (
    BEST_RULE,
    PAIR_RULE,
    WORST_RULE,
    Wanted,
    best_and_worst,
    choose,
    crash_seeds,
    pair_seed,
)
from drive_il.recording.animation import INTERPOLATION_NOTE, SUBSTEP_NOTE

PNG = base64.b64decode(
    "iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAYAAAAfFcSJAAAADUlEQVR42mP8z8BQDwAEhQGAhKmMIQAAAABJRU5ErkJggg=="
)


def _rows(*spec: tuple[int, bool, float], error_seed: int | None = None) -> tuple[Episode, ...]:
    rows = [Episode(seed=s, collided=c, progress_m=p) for s, c, p in spec]
    if error_seed is not None:
        rows.append(Episode(seed=error_seed, collided=False, error="no gap"))
    return tuple(rows)


def test_best_is_the_safe_episode_with_most_progress_and_worst_the_shortest_crash():
    rows = _rows((3, False, 500.0), (1, True, 100.0), (2, False, 700.0), (4, True, 50.0), error_seed=5)
    best, worst = best_and_worst(rows)
    assert (best.seed, worst.seed) == (2, 4)


def test_without_a_crash_the_worst_is_the_shortest_drive_and_ties_take_the_lower_seed():
    best, worst = best_and_worst(_rows((3, False, 500.0), (1, False, 500.0), (2, False, 200.0)))
    assert (best.seed, worst.seed) == (1, 2)
    best, worst = best_and_worst(_rows((7, True, 90.0), (6, True, 90.0)))
    assert best.seed == 6 and worst.seed == 6, "only crashes: the best is the longest of them"
    assert best_and_worst(_rows(error_seed=1)) is None


def test_the_pair_seed_is_the_first_discordant_one_else_the_largest_progress_gap():
    bc = _rows((1, False, 500.0), (2, True, 100.0), (3, True, 50.0))
    dagger = _rows((1, False, 400.0), (2, True, 600.0), (3, False, 700.0))
    assert pair_seed(bc, dagger) == 3
    assert pair_seed(bc[:2], dagger[:2]) == 2, "no discordant seed: the largest progress difference"
    assert pair_seed(bc[:1], _rows((9, False, 1.0))) is None


def test_every_crash_in_seed_order():
    assert crash_seeds(_rows((5, True, 1.0), (2, False, 1.0), (3, True, 1.0), error_seed=4)) == [3, 5]


def test_choose_names_every_clip_with_its_seed_and_policies():
    dagger = Wanted("dagger_round_2", None, _rows((1, False, 500.0), (2, True, 100.0)))
    bc = Wanted("bc_800", None, _rows((1, True, 80.0), (2, True, 90.0)))
    expert = Wanted("expert", None, _rows((1, False, 600.0), (2, False, 610.0)))
    clips = choose(dagger, bc, [expert])
    assert [(c.kind, c.policies, c.seed) for c in clips] == [
        (ClipKind.BEST, ("dagger_round_2",), 1),
        (ClipKind.WORST, ("dagger_round_2",), 2),
        (ClipKind.PAIR, ("bc_800", "dagger_round_2"), 1),
        (ClipKind.CRASH, ("dagger_round_2",), 2),
        (ClipKind.CRASH, ("bc_800",), 1),
        (ClipKind.CRASH, ("bc_800",), 2),
    ]
    assert clips[2].collided == (True, False) and clips[2].progress_m == (80.0, 500.0)
    assert len({c.path for c in clips}) == len(clips)


def _with_clips(root: Path, crashes: int, frames: str | None = None) -> Path:
    run_dir = make_run(root, bc=BC, dagger=GOOD_DAGGER, gifs=False)
    meta = json.loads((run_dir / "run.json").read_text())
    clips = [
        {"path": "eval/best.gif", "kind": "best", "policies": ["dagger_round_2"], "seed": 1004,
         "collided": [False], "progress_m": [900.0], "logs": ["eval/clips_dagger_round_2_part0.mcap"]},
        {"path": "eval/worst.gif", "kind": "worst", "policies": ["dagger_round_2"], "seed": 1000,
         "collided": [True], "progress_m": [120.0], "logs": ["eval/clips_dagger_round_2_part0.mcap"]},
        {"path": "eval/pair.gif", "kind": "pair", "policies": ["bc_2400", "dagger_round_2"], "seed": 1001,
         "collided": [True, False], "progress_m": [300.0, 880.0], "logs": ["a.mcap", "b.mcap"]},
        *({"path": f"eval/crash{k}.png", "kind": "crash", "policies": ["bc_2400"], "seed": 1000 + k,
           "collided": [True], "progress_m": [100.0 + k], "logs": ["eval/clips_bc_2400_part0.mcap"]}
          for k in range(crashes)),
    ]  # fmt: skip
    for c in clips:
        (run_dir / c["path"]).write_bytes(GIF if c["path"].endswith(".gif") else PNG)
        c.update({"frames": frames} if frames is not None else {})
    (run_dir / "run.json").write_text(json.dumps(meta | {"clips": clips}))
    return run_dir


def _section(run_dir: Path, title: str) -> str:
    return (run_dir / "summary.md").read_text().split(f"## {title}\n", 1)[1].split("\n## ", 1)[0]


def test_the_report_defines_best_and_worst_names_seeds_and_shows_every_crash(tmp_path):
    run_dir = _with_clips(tmp_path, crashes=2)
    write_report(run_dir)
    episodes = _section(run_dir, "Episodes")
    assert BEST_RULE in episodes and WORST_RULE in episodes and "interpolated" in episodes
    assert "dagger_round_2, best: seed 1004, no collision, 900 m" in episodes
    assert "dagger_round_2, worst: seed 1000, collision, 120 m" in episodes
    pair = _section(run_dir, "BC and DAgger on the same seed")
    assert PAIR_RULE in pair and "seed 1001: top bc_2400, bottom dagger_round_2" in pair
    crashes = _section(run_dir, "Crashes")
    assert "bc_2400: seed 1000, collision" in crashes and "bc_2400: seed 1001, collision" in crashes
    assert ": 2, each the terminal world" in crashes
    page = (run_dir / "report.html").read_text()
    assert page.count("data:image/gif;base64,") == 3 and page.count("data:image/png;base64,") >= 2
    assert page.count("<figure class='thumb'>") == 2


def test_clips_drawn_from_physics_steps_say_so_and_older_ones_say_interpolated(tmp_path):
    run_dir = _with_clips(tmp_path / "new", crashes=1, frames="simulated")
    write_report(run_dir)
    for title in ("Episodes", "BC and DAgger on the same seed"):
        text = _section(run_dir, title)
        assert SUBSTEP_NOTE in text and INTERPOLATION_NOTE not in text
    assert "900 m (one frame per physics step)" in _section(run_dir, "Episodes")
    old = _with_clips(tmp_path / "old", crashes=1)
    write_report(old)
    assert INTERPOLATION_NOTE in _section(old, "Episodes") and SUBSTEP_NOTE not in _section(old, "Episodes")
    assert "900 m (frames interpolated between decisions)" in (old / "report.html").read_text()


def test_no_crash_says_so(tmp_path):
    run_dir = _with_clips(tmp_path, crashes=0)
    write_report(run_dir)
    assert "No collisions in the final evaluation of expert, bc_2400, dagger_round_2." in _section(
        run_dir, "Crashes"
    )


def test_a_listed_clip_that_is_missing_or_of_an_unknown_kind_is_one_line(tmp_path):
    run_dir = _with_clips(tmp_path, crashes=1)
    (run_dir / "eval" / "crash0.png").unlink()
    with pytest.raises(RunFolderError, match=r"crash0\.png: listed in run\.json but cannot be read"):
        load_run(run_dir)
    meta = json.loads((run_dir / "run.json").read_text())
    meta["clips"][0]["kind"] = "finest"
    (run_dir / "run.json").write_text(json.dumps(meta))
    with pytest.raises(
        RunFolderError, match=r"run\.json: clips\[0\]\.kind: expected one of best, worst, pair, crash"
    ):
        load_run(run_dir)


def test_an_older_folder_keeps_its_bare_animations(tmp_path):
    run_dir = make_run(tmp_path, bc=BC, dagger=GOOD_DAGGER)
    write_report(run_dir)
    page = (run_dir / "report.html").read_text()
    assert "<h2>Episodes</h2>" in page and "<h2>Crashes</h2>" not in page
