"""Policies by name: built-ins, student folders, and your own module:function."""

from __future__ import annotations

import pytest


def test_your_own_module_function_is_a_policy_factory():
    import pickle

    from drive_il.errors import PolicyError
    from drive_il.policies.registry import policy_factory
    from drive_il.scenarios import load_scenario

    factory = policy_factory("examples.constant_policy:make")
    assert pickle.loads(pickle.dumps(factory)) is factory, "pool workers import it by name"
    assert factory(load_scenario("highway")).name == "keep-lane"
    with pytest.raises(PolicyError, match="cannot import"):
        policy_factory("examples.nowhere:make")
    with pytest.raises(PolicyError, match="not a function"):
        policy_factory("math:pi")
