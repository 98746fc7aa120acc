"""The theory commands' user errors: one line on stderr, exit 2."""

from __future__ import annotations

from drive_il.cli.main import main


def test_select_refuses_a_missing_candidate(tmp_path, capsys):
    code = main(
        ["select", str(tmp_path / "nope"), str(tmp_path), "--demos", "x.mcap", "--scenario", "highway"]
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "nope" in err[0]


def test_a_pool_needs_the_exp_weights_learner(tmp_path, capsys):
    code = main(["dagger", "highway", "--demos", "x.mcap", "--pool", "a", "b", "--out", str(tmp_path)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and err == ["--pool: only --learner exp-weights takes a pool"]


def test_select_needs_two_candidates(tmp_path, capsys):
    code = main(
        ["select", str(tmp_path), "--demos", "x.mcap", "--scenario", "highway", "--out", str(tmp_path)]
    )
    assert code == 2 and len(capsys.readouterr().err.strip().splitlines()) == 1
