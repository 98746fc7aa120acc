"""The veto and an ensemble's combined head (:mod:`drive_il.learning.veto`), on synthetic head outputs."""

from __future__ import annotations

import numpy as np
import pytest


def test_members_combine_as_mean_probabilities():
    """Synthetic heads: the combined logits are the log of the mean softmax, the collision logits the logit
    of the mean sigmoid; one member gives its own log-softmax and its own collision logits."""
    from drive_il.learning.veto import combine_members

    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(4, 10)), rng.normal(size=(4, 10))
    combined = combine_members([a, b]).astype(np.float64)

    def softmax(x):
        e = np.exp(x - x.max(axis=1, keepdims=True))
        return e / e.sum(axis=1, keepdims=True)

    def sigmoid(x):
        return 1 / (1 + np.exp(-x))

    np.testing.assert_allclose(
        np.exp(combined[:, :5]), (softmax(a[:, :5]) + softmax(b[:, :5])) / 2, rtol=1e-6
    )
    np.testing.assert_allclose(
        sigmoid(combined[:, 5:]), (sigmoid(a[:, 5:]) + sigmoid(b[:, 5:])) / 2, rtol=1e-6
    )
    alone = combine_members([a]).astype(np.float64)
    np.testing.assert_allclose(alone[:, 5:], a[:, 5:], rtol=1e-5)
    np.testing.assert_allclose(np.exp(alone[:, :5]), softmax(a[:, :5]), rtol=1e-6)
    confident = combine_members([np.full((1, 10), 40.0), np.full((1, 10), 40.0)])
    assert np.isfinite(confident).all() and confident[0, 5] == pytest.approx(40.0, rel=1e-3), (
        "a collision logit of 40 keeps its precision: 1 - p is taken as the sigmoid of -40"
    )


def test_the_max_veto_takes_the_members_highest_collision_logit_and_keeps_the_mean_action_logits():
    from drive_il.config_student import EnsembleVeto
    from drive_il.learning.veto import combine_members

    rng = np.random.default_rng(3)
    a, b, c = (rng.normal(size=(6, 10)).astype(np.float32) for _ in range(3))
    cautious = combine_members([a, b, c], veto=EnsembleVeto.MAX)
    np.testing.assert_array_equal(cautious[:, 5:], np.maximum(np.maximum(a, b), c)[:, 5:])
    np.testing.assert_array_equal(cautious[:, :5], combine_members([a, b, c])[:, :5])


def test_lane_changes_get_their_own_threshold_and_the_rest_share_one():
    from drive_il.learning.veto import per_action_thresholds

    assert per_action_thresholds(0.3, lane=0.05) == (0.05, 0.3, 0.05, 0.3, 0.3), (
        "LEFT, IDLE, RIGHT, FASTER, SLOWER"
    )
    assert per_action_thresholds(0.2) == (0.2,) * 5
