"""benchmarks/expert_quality.py --seed-offset: a fresh draw skips the seeds looked at before."""

import pytest

from drive_il.errors import ConfigError
from drive_il.scenarios import load_scenario


@pytest.fixture(scope="module")
def quality(benchmark_script):
    with benchmark_script("expert_quality") as module:
        yield module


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
