import numpy as np

from drive_il.experts.planner import decide
from drive_il.sim.actions import MetaAction

FIRST = np.array(
    [int(a) for a in (MetaAction.IDLE, MetaAction.LANE_LEFT, MetaAction.SLOWER, MetaAction.IDLE)]
)


def test_without_a_margin_the_cheapest_candidate_wins():
    assert decide(np.array([1.0, 0.99, 2.0, 3.0]), FIRST, margin=0.0) == 1


def test_idle_is_kept_when_the_gain_is_within_the_margin():
    assert decide(np.array([1.0, 0.95, 2.0, 3.0]), FIRST, margin=0.1) == 0


def test_a_clear_gain_beats_the_margin():
    assert decide(np.array([1.0, 0.5, 2.0, 3.0]), FIRST, margin=0.1) == 1


def test_the_best_idle_candidate_is_the_one_kept():
    assert decide(np.array([1.0, 0.95, 2.0, 0.97]), FIRST, margin=0.1) == 3
