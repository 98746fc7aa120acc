"""benchmarks/expert_quality.py --seed-offset: a fresh draw skips the seeds looked at before."""

import importlib.util
import sys
from pathlib import Path

import pytest

from drive_il.errors import ConfigError
from drive_il.scenarios import load_scenario

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "expert_quality.py"


@pytest.fixture(scope="module")
def quality():
    spec = importlib.util.spec_from_file_location("expert_quality", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up while being built
    try:
        spec.loader.exec_module(module)
        yield module
    finally:
        sys.modules.pop(spec.name, None)


def test_the_offset_skips_the_first_seeds_of_the_range(quality):
    scenario = load_scenario("roundabout")
    start = scenario.seeds.eval.start
    assert quality.drawn_seeds(scenario, "eval", episodes=3) == [start, start + 1, start + 2]
    assert quality.drawn_seeds(scenario, "eval", episodes=2, offset=100) == [start + 100, start + 101]
    v = scenario.seeds.validation.start
    assert quality.drawn_seeds(scenario, "validation", episodes=1, offset=5) == [v + 5]


def test_an_offset_past_the_range_or_below_zero_is_an_error(quality):
    scenario = load_scenario("roundabout")
    with pytest.raises(ConfigError):
        quality.drawn_seeds(scenario, "eval", episodes=1, offset=scenario.seeds.eval.count)
    with pytest.raises(ConfigError):
        quality.drawn_seeds(scenario, "eval", episodes=1, offset=-1)
