"""highway-env state that outlives an environment: class attributes its environments assign.

highway-env's intersection environments (v0-v2) set ``DISTANCE_WANTED``, ``COMFORT_ACC_MAX`` and
``COMFORT_ACC_MIN`` on the other vehicles' *class* at every reset. Every later episode of any other
scenario in that process then drove with them: the same scenario and seed gave another episode
depending on what the process had run before (the executor test caught it: one worker that had
driven an intersection disagreed with fresh ones). :func:`restore_class_defaults`, called before each
reset, puts back the values the classes were defined with; an intersection's own reset sets its
values again, so its episodes are as highway-env makes them.
"""

from __future__ import annotations

from highway_env.vehicle import behavior

ATTRIBUTES = ("DISTANCE_WANTED", "COMFORT_ACC_MAX", "COMFORT_ACC_MIN")
"""The class attributes highway-env 1.12.1's environments assign (``intersection_env.py``)."""


def _defaults() -> dict[type, dict[str, object]]:
    classes = [
        c for c in vars(behavior).values() if isinstance(c, type) and issubclass(c, behavior.IDMVehicle)
    ]
    return {c: {a: c.__dict__[a] for a in ATTRIBUTES if a in c.__dict__} for c in classes}


_DEFAULTS = _defaults()
"""Each IDM-family class's own values, read when drive-il first imports highway-env (before any reset)."""


def restore_class_defaults() -> None:
    """Undo what earlier environments assigned to the IDM-family classes (module docstring)."""
    for cls, own in _DEFAULTS.items():
        for name in ATTRIBUTES:
            if name in own:
                setattr(cls, name, own[name])
            elif name in cls.__dict__:
                delattr(cls, name)
