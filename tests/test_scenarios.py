"""Finding and loading scenarios: shipped names and paths, the backend's own checks, a config free of simulators."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from drive_il.errors import ConfigError
from drive_il.scenarios import load_scenario, resolve_scenario_path, shipped_scenarios

REQUIRED = {"highway", "highway-dense", "merge", "roundabout"}


def _base() -> dict:
    return yaml.safe_load(resolve_scenario_path("highway").read_text())


def test_required_scenarios_ship_and_load():
    assert set(shipped_scenarios()) >= REQUIRED
    for name in shipped_scenarios():
        scenario = load_scenario(name)
        assert scenario.name == name, "a shipped file's name field matches its file name"


def test_path_or_name():
    path = resolve_scenario_path("highway")
    assert load_scenario(str(path)).content_hash() == load_scenario("highway").content_hash()


def test_backend_checks_env_id_and_overrides(tmp_path: Path):
    doc = _base()
    doc["road"]["env_id"] = "highway-fats-v0"
    (tmp_path / "a.yaml").write_text(yaml.safe_dump(doc))
    with pytest.raises(ConfigError) as info:
        load_scenario(tmp_path / "a.yaml")
    assert str(info.value).endswith(
        "road.env_id: unknown highway-env environment 'highway-fats-v0' (did you mean 'highway-fast-v0'?)"
    )
    doc = _base()
    doc["road"]["env_id"] = "roundabout-v1"
    (tmp_path / "b.yaml").write_text(yaml.safe_dump(doc))
    with pytest.raises(ConfigError) as info:
        load_scenario(tmp_path / "b.yaml")
    assert "road.lanes: roundabout-v1 has no 'lanes_count' setting" in str(info.value)


def test_missing_scenario_names_the_path():
    with pytest.raises(ConfigError) as info:
        load_scenario("no/such/file.yaml")
    assert str(info.value).startswith("no/such/file.yaml: no such file or shipped scenario")
    with pytest.raises(ConfigError) as info:
        load_scenario("highwya")
    assert "did you mean 'highway'" in str(info.value)


def test_the_typed_configuration_imports_no_simulator():
    probe = (
        "import sys, drive_il.config; print(sorted(m for m in sys.modules if m.startswith('drive_il.sim')))"
    )
    result = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "[]"
