"""Scheffé tournament on synthetic occupancies, the documented discretisation, and `select` on highway-env."""

from __future__ import annotations

import numpy as np
import pytest

from drive_il.config import Gate
from drive_il.evaluation.run_report import write_report
from drive_il.jobs import files
from drive_il.learning.bc import train_student
from drive_il.learning.selection import (
    CELLS,
    ENDED,
    discretise,
    occupancy,
    plug_in_tv,
    ranks,
    scheffe_sets,
    select,
    tournament,
)
from drive_il.policies.registry import policy_factory
from drive_il.recording.dataset import load_dataset
from drive_il.rollout.collection import record_episodes

from .conftest import tiny_highway


def test_scheffe_witness_attains_the_tv_distance():
    p = np.array([[0.5, 0.3, 0.2], [0.1, 0.3, 0.6]])
    (i, j, a), _ = scheffe_sets(p)
    assert (i, j) == (0, 1) and a.tolist() == [True, False, False]
    assert p[0] @ a - p[1] @ a == pytest.approx(plug_in_tv(p[0], p[1]))


def test_tournament_picks_the_candidate_that_matches_the_expert():
    expert = np.array([0.2, 0.5, 0.3])
    candidates = np.array([[0.6, 0.2, 0.2], [0.25, 0.45, 0.3], [0.1, 0.1, 0.8]])
    gaps, _ = tournament(candidates, expert)
    assert int(np.argmin(gaps)) == 1
    assert all(g <= plug_in_tv(c, expert) + 1e-12 for g, c in zip(gaps, candidates, strict=True))


def test_crashed_episodes_spend_their_missing_steps_in_the_absorbing_cell():
    cells = np.array([0, 1, 2, 0, 1])
    occ = occupancy(cells, np.array([0, 0, 0, 1, 1]), horizon_steps=3, crashed={1})
    assert occ[ENDED] == pytest.approx(1 / 6) and occ.sum() == pytest.approx(1.0)


def test_discretisation_reads_lane_speed_gap_and_action():
    obs = np.zeros((2, 6, 7), np.float32)
    obs[:, 0, 4] = [0, 2]  # lanes to the right
    obs[:, 0, 1] = [20, 30]  # speed
    obs[0, 1, :3] = [1, 10, 0.5]  # a vehicle 10 m ahead in lane
    cells = discretise(obs, np.array([1, 4]))
    assert cells.tolist() == [(0 * 3 + 0) * 3 * 5 + 0 * 5 + 1, ((2 * 3 + 2) * 3 + 2) * 5 + 4]
    assert cells.max() < CELLS


def test_ranks():
    assert ranks([0.3, 0.1, 0.2]) == [3, 1, 2]


def test_select_on_highway(tmp_path):
    scenario = tiny_highway(duration_s=4, epochs=2, hidden=(8,), dagger={"gate": Gate.NONE})
    (chunk,) = record_episodes(scenario, policy_factory("expert"), [0, 1], tmp_path / "d.mcap")
    data = load_dataset([chunk.path])
    folders = [
        train_student(data, scenario=scenario, name=f"c{k}").save(tmp_path / f"c{k}") for k in range(2)
    ]
    result = select(
        scenario,
        candidates=folders,
        demos=[chunk.path],
        out_dir=tmp_path,
        episodes=1,
        eval_episodes=1,
    )
    assert sorted(result["rank_by_tv"]) == [1, 2] and result["chosen"] in {str(f) for f in folders}
    assert all(0 <= c["tv_gap"] <= c["plug_in_tv"] + 1e-12 for c in result["candidates"])
    files.write_json(tmp_path / "select.json", result)  # as `drive-il select` does
    md = write_report(tmp_path).summary_md.read_text()
    assert "## Distribution matching selection (select.json)" in md and f"chose {result['chosen']}" in md
    assert "collisions [95% Wilson] of 1" in md
