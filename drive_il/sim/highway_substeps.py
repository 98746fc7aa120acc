"""highway-env's physics steps inside a decision, seen through its own per-frame hook.

``AbstractEnv._simulate`` runs ``simulation_hz / decision_hz`` physics steps per decision and calls
``self._automatic_rendering()`` after every one but the last (highway-env 1.12.1,
``highway_env/envs/common/abstract.py``); upstream that only renders when a viewer is open. While
a decision runs with sub-steps wanted, :func:`capturing` shadows that method on the *instance* with
one that first does what upstream does and then calls ``capture``, and removes it afterwards.
It is installed for the length of one ``env.step`` only, so a deep copy (:meth:`clone`) taken
between decisions never carries it, and a backend that did not ask pays nothing.

``capture`` must only read the simulation: it runs between two physics steps, and anything it
changed would change the episode (the tests compare decision worlds bit for bit with it off).
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator

HOOK = "_automatic_rendering"


@contextlib.contextmanager
def capturing(env, capture: Callable[[], None]) -> Iterator[None]:
    """While the block runs, ``capture()`` after each of ``env``'s physics steps but a decision's last."""
    upstream = getattr(type(env), HOOK)

    def hook() -> None:
        upstream(env)
        capture()

    setattr(env, HOOK, hook)
    try:
        yield
    finally:
        delattr(env, HOOK)  # the instance attribute: the class's method shows through again


def substep_time_s(start_s: float, frame: int, simulation_hz: int) -> float:
    """Simulation time after physics step ``frame`` (1-based) of a decision that began at ``start_s`` [s].

    Not ``env.time``: highway-env advances it by a whole decision before it simulates the decision.
    """
    return float(start_s + frame / simulation_hz)
