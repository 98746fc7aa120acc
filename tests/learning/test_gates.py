"""The takeover gate as a pure state machine."""

from __future__ import annotations

from drive_il.config import Gate
from drive_il.learning.gates import Judgement, TakeoverGate, TakeoverReason


def gate(kind: Gate = Gate.SAFETY, **kw) -> TakeoverGate:
    params = {
        "takeover_ttc_s": 2.0,
        "handback_ttc_s": 4.0,
        "min_takeover_steps": 2,
        "safe_steps_to_handback": 2,
    }
    return TakeoverGate(gate=kind, **(params | kw))


CALM = Judgement(student_collides=False, ttc_s=10.0, disagrees=False)
CRASHING = Judgement(student_collides=True, ttc_s=10.0, disagrees=True)
CLOSE = Judgement(student_collides=False, ttc_s=1.0, disagrees=False)
BETWEEN = Judgement(student_collides=False, ttc_s=3.0, disagrees=False)


def test_calm_driving_never_hands_over():
    g = gate()
    assert all(g.step(CALM) is TakeoverReason.NONE for _ in range(20))
    assert g.takeovers == 0


def test_fires_on_predicted_collision_and_on_low_ttc():
    assert gate().step(CRASHING) is TakeoverReason.PREDICTED_COLLISION
    assert gate().step(CLOSE) is TakeoverReason.LOW_TTC


def test_holds_for_the_minimum_then_hands_back_after_safe_steps():
    g = gate(min_takeover_steps=3, safe_steps_to_handback=2)
    reasons = [g.step(j) for j in (CLOSE, CALM, CALM, CALM, CALM)]
    assert reasons[:3] == [TakeoverReason.LOW_TTC, TakeoverReason.HOLDING, TakeoverReason.HOLDING]
    assert reasons[3] is TakeoverReason.NONE, "3 steps done and 2 safe in a row: hand back"
    assert reasons[4] is TakeoverReason.NONE and g.takeovers == 1


def test_hysteresis_keeps_the_expert_between_the_thresholds():
    g = gate(min_takeover_steps=1, safe_steps_to_handback=1)
    g.step(CLOSE)
    assert all(g.step(BETWEEN) for _ in range(10)), "TTC 3 s is above takeover (2) but below handback (4)"
    assert g.step(CALM) is TakeoverReason.NONE


def test_discrepancy_gate_needs_disagreement_in_a_risky_state():
    g = gate(Gate.DISCREPANCY)
    assert g.step(Judgement(student_collides=False, ttc_s=3.0, disagrees=False)) is TakeoverReason.NONE
    assert g.step(Judgement(student_collides=False, ttc_s=10.0, disagrees=True)) is TakeoverReason.NONE
    assert (
        g.step(Judgement(student_collides=False, ttc_s=3.0, disagrees=True))
        is TakeoverReason.DISAGREEMENT_IN_RISK
    )


def test_no_gate_is_plain_dagger():
    g = gate(Gate.NONE)
    assert g.step(CRASHING) is TakeoverReason.NONE and g.takeovers == 0


def test_reset_between_episodes():
    g = gate()
    g.step(CLOSE)
    g.reset()
    assert not g.active and g.takeovers == 0
