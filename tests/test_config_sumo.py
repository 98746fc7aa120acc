"""The files a SUMO scenario names stay in its folder unless the file spells out an absolute path."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from drive_il.errors import ConfigError
from drive_il.scenarios import load_scenario


def _with(path: Path, **sumo) -> Path:
    doc = yaml.safe_load(path.read_text())
    doc["sumo"] |= sumo
    path.write_text(yaml.safe_dump(doc))
    return path


def test_relative_paths_resolve_inside_the_scenario_folder(sumo_scenario_file, tmp_path: Path):
    scenario = load_scenario(sumo_scenario_file())
    assert Path(scenario.sumo.network) == (tmp_path / "road.nod.xml").resolve()


@pytest.mark.parametrize("field", ["network", "edges", "routes"])
def test_a_relative_path_that_climbs_out_of_the_folder_is_refused(sumo_scenario_file, tmp_path: Path, field):
    outside = tmp_path.parent / f"elsewhere-{field}.xml"
    value = f"../{outside.name}"
    path = _with(sumo_scenario_file(), **{field: [value] if field == "routes" else value})
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    (line,) = str(info.value).splitlines()
    assert line.startswith(f"{path}: sumo.{field}: '{value}' leaves the scenario's folder ")
    assert "give its absolute path" in line


def test_an_absolute_path_in_the_users_own_file_is_honoured(
    sumo_scenario_file, tmp_path: Path, tmp_path_factory
):
    scenario_file = sumo_scenario_file()
    elsewhere = tmp_path_factory.mktemp("shared")  # a folder beside, not inside, the scenario's
    (elsewhere / "road.rou.xml").write_text((tmp_path / "road.rou.xml").read_text())
    path = _with(scenario_file, routes=[str(elsewhere / "road.rou.xml")])
    assert load_scenario(path).sumo.routes == (str((elsewhere / "road.rou.xml").resolve()),)


def test_a_dotted_path_that_stays_inside_is_fine(sumo_scenario_file, tmp_path: Path):
    (tmp_path / "sub").mkdir()
    path = _with(sumo_scenario_file(), network="sub/../road.nod.xml")
    assert Path(load_scenario(path).sumo.network) == (tmp_path / "road.nod.xml").resolve()


def test_internal_lanes_change_the_world_hash_only_when_on(sumo_scenario_file):
    path = sumo_scenario_file()
    off = load_scenario(path)
    assert "internal_lanes" not in off.sumo.fingerprint(), "scenarios from before the option keep their hash"
    on = load_scenario(_with(path, internal_lanes=True))
    assert on.sumo.internal_lanes and on.world_hash() != off.world_hash()
