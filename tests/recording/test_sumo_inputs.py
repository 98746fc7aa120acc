"""A SUMO log carries its input files: it replays after they move, and never reads or writes where it says."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from drive_il.config import Scenario
from drive_il.policies.registry import policy_factory
from drive_il.recording.reader import read_metadata
from drive_il.recording.replay import replay, scenario_of
from drive_il.recording.sumo_inputs import check_named_files, expected_fields, file_name, relocate
from drive_il.rollout.collection import record_episodes
from drive_il.scenarios import load_scenario


def test_relocated_files_get_names_and_a_folder_drive_il_chooses(tmp_path: Path):
    document = {"sumo": {"network": "/etc/x.nod.xml", "edges": "/etc/passwd", "connections": None,
                         "routes": ["/a/../../r.xml"], "cache_dir": "/etc/cron.d"}}  # fmt: skip
    inputs = {"network": "<nodes/>", "edges": "<edges/>", "routes.0": "<routes/>"}
    sumo = relocate(document, inputs, cache=tmp_path / "cache")["sumo"]
    folder = Path(sumo["network"]).parent
    assert folder.parent == tmp_path / "cache" / "inputs" and sumo["cache_dir"] == str(tmp_path / "cache")
    assert [Path(p).name for p in (sumo["network"], sumo["edges"], *sumo["routes"])] == [
        "network.nod.xml", "edges.edg.xml", "routes-0.rou.xml"
    ]  # fmt: skip
    assert Path(sumo["edges"]).read_text() == "<edges/>"
    assert relocate(document, inputs, cache=tmp_path / "cache")["sumo"] == sumo, (
        "content-addressed: same folder"
    )
    with pytest.raises(ValueError, match="do not match"):
        relocate(document, {"network": "<nodes/>"}, cache=tmp_path / "cache")
    assert (
        expected_fields(document["sumo"]) == set(inputs)
        and file_name("network", "a.net.xml") == "network.net.xml"
    )


@pytest.fixture
def sumo_log(sumo_scenario_file, tmp_path: Path, monkeypatch) -> tuple[Path, Scenario]:
    """One short expert episode on the tiny SUMO road, logged; the working folder is ``tmp_path/work``."""
    (tmp_path / "work").mkdir()
    monkeypatch.chdir(tmp_path / "work")
    scenario = load_scenario(sumo_scenario_file())
    scenario = scenario.model_copy(update={"sumo": scenario.sumo.model_copy(update={"duration_s": 3})})
    (chunk,) = record_episodes(
        scenario, policy_factory("expert"), [1], tmp_path / "work" / "log.mcap", whole=True
    )
    return chunk.path, scenario


def test_a_log_replays_after_its_scenario_folder_moved(sumo_log, tmp_path: Path):
    log, scenario = sumo_log
    world = scenario.world_hash()
    shutil.move(tmp_path / "road.nod.xml", tmp_path / "moved.nod.xml")
    (tmp_path / "road.rou.xml").unlink()
    result = replay(log, verify=True)
    assert result.divergence is None and result.steps > 0
    replayed = scenario_of(log)
    assert replayed.world_hash() == read_metadata(log).world_hash == world, (
        "the same world, from the log's own copy of the files"
    )
    cache = Path("logs/sumo-cache").resolve()
    assert Path(replayed.sumo.cache_dir).resolve() == cache, "not the cache_dir the log's config names"
    assert all(Path(p).resolve().is_relative_to(cache) for p in replayed.sumo.files().values())
    assert not (tmp_path / "cache" / "inputs").exists()


def test_an_older_log_replays_only_from_the_unchanged_files_it_names(sumo_log, tmp_path: Path):
    log, _ = sumo_log
    named = Scenario.model_validate(read_metadata(log).scenario_config)
    world = read_metadata(log).world_hash
    assert check_named_files(named, world) is None
    routes = tmp_path / "road.rou.xml"
    routes.write_text(routes.read_text().replace('probability="0.3"', 'probability="0.4"'))
    assert check_named_files(named, world) == "its SUMO files changed since it was recorded"
    routes.unlink()
    assert check_named_files(named, world) == f"sumo.routes.0: {routes.resolve()} is gone (moved?)"
