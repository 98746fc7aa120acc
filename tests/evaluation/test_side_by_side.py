"""Policies side by side on shared seeds, each paired with the first: real highway-env episodes."""

from __future__ import annotations

from drive_il.evaluation.side_by_side import side_by_side
from drive_il.policies.registry import policy_factory
from drive_il.rollout.executors import InProcess
from drive_il.scenarios import load_scenario


def test_each_policy_drives_the_same_seeds_and_the_first_is_the_baseline():
    scenario = load_scenario("highway")
    scenario = scenario.model_copy(update={"road": scenario.road.model_copy(update={"duration_s": 5})})
    seeds = [200000, 200001, 200002]
    policies = [
        ("autopilot", policy_factory("autopilot")),
        ("autopilot again", policy_factory("autopilot")),
        ("lookahead", policy_factory("lookahead")),
    ]
    with InProcess() as executor:
        driven = list(side_by_side(scenario, policies, seeds, executor=executor))
    assert [d.name for d in driven] == ["autopilot", "autopilot again", "lookahead"]
    assert all(sorted(d.collided) == seeds for d in driven)
    first, same, other = driven
    assert first.against_first is None and "vs the first" not in first.line
    assert same.collided == first.collided and same.mean_speed_mps == first.mean_speed_mps, (
        "seeded: the same episodes"
    )
    assert (same.against_first.only_a, same.against_first.only_b, same.against_first.p_value) == (0, 0, 1.0)
    assert other.against_first.n == 3 and f"{sum(other.collided.values())}/3 collisions" in other.line


def test_a_progress_line_while_each_policy_drives():
    scenario = load_scenario("highway")
    scenario = scenario.model_copy(update={"road": scenario.road.model_copy(update={"duration_s": 2})})
    heard: list[str] = []
    policies = [("autopilot", policy_factory("autopilot")), ("  indented", policy_factory("autopilot"))]
    with InProcess() as executor:
        list(side_by_side(scenario, policies, [200000, 200001, 200002], executor=executor, on_event=heard.append,
                          every_s=0.0))  # fmt: skip
    # every episode but each policy's last (its result line says the rest), named without the indent
    assert [h.split(",")[0] for h in heard] == ["autopilot: 1/3 episodes", "autopilot: 2/3 episodes",
                                                "indented: 1/3 episodes", "indented: 2/3 episodes"]  # fmt: skip
