"""Shared helpers for the learner tests: a cut-down default scenario."""

from __future__ import annotations

from drive_il.config import Scenario, load_scenario


def tiny_highway(
    *,
    duration_s: float,
    epochs: int = 3,
    hidden: tuple[int, ...] = (16,),
    dagger: dict | None = None,
    **sections,
) -> Scenario:
    """The shipped highway scenario with short episodes and a tiny student, plus any section overrides.

    ``sections`` maps a scenario section (``aggrevate``, ``exp_weights``...) to the fields to change.
    """
    s = load_scenario("highway")
    update = {
        "road": s.road.model_copy(update={"duration_s": duration_s}),
        "student": s.student.model_copy(update={"epochs": epochs, "hidden": hidden}),
        "dagger": s.dagger.model_copy(update=dagger or {}),
    }
    update |= {name: getattr(s, name).model_copy(update=values) for name, values in sections.items()}
    return s.model_copy(update=update)
