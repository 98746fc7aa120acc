"""benchmarks/pool_retrains.py: every (network seed, episode seed) pair in one test, and its refusals."""

import json
from pathlib import Path

import pytest


@pytest.fixture(scope="module")
def pool(benchmark_script):
    with benchmark_script("pool_retrains") as module:
        yield module


def records(path: Path, crashes: dict[int, set[int]], episodes=range(10), speed=24.0) -> Path:
    """A --records file: per network seed, the episode seeds it crashed on."""
    path.write_text(json.dumps({
        f"logs/x/seed_{k}": {"collided": {str(e): e in crashed for e in episodes}, "mean_speed_mps": speed}
        for k, crashed in crashes.items()
    }))  # fmt: skip
    return path


def test_networks_are_matched_by_seed_and_pooled_over_shared_episodes(pool, tmp_path, capsys):
    base = records(tmp_path / "a.json", {0: {1, 2, 3}, 1: {4}})
    new = records(tmp_path / "b.json", {0: {1}, 1: {4, 5}, 2: {0, 1, 2}}, episodes=range(5, 15))
    assert pool.pool([base, new]) == 0
    line = capsys.readouterr().out.splitlines()[1]
    # shared: networks 0 and 1 on episodes 5-9, where only the new network 1 crashed (episode 5)
    assert "networks 0,1: 0, 1 collisions; pooled 1/10" in line
    assert "only this 1, only the first 0" in line


@pytest.mark.parametrize(
    ("text", "why"),
    [
        ("[1, 2]", "not a retrain_seeds.py --records file"),
        ('{"seed_0": {"collided": {}}}', "not a retrain_seeds.py --records file"),
        (
            json.dumps({f"{d}/seed_0": {"collided": {}, "mean_speed_mps": 1.0} for d in "ab"}),
            "two networks of seed 0",
        ),
    ],
)
def test_files_it_cannot_pool_are_one_line(pool, tmp_path, text, why):
    path = tmp_path / "r.json"
    path.write_text(text)
    with pytest.raises(pool.Refused, match=why):
        pool.pool([path])


def test_no_common_episodes_is_refused(pool, tmp_path):
    base = records(tmp_path / "a.json", {0: {1}})
    other = records(tmp_path / "b.json", {0: {1}}, episodes=range(100, 110))
    with pytest.raises(pool.Refused, match="no episode seed in common"):
        pool.pool([base, other])
