"""Build the backend a scenario names; the one place that maps a backend kind to its module."""

from __future__ import annotations

from drive_il.config import BackendKind, Scenario
from drive_il.sim.backend import Backend


def make_backend(scenario: Scenario) -> Backend:
    """A fresh backend for ``scenario``. Import is deferred so one simulator never loads the other."""
    if scenario.backend is BackendKind.HIGHWAY:
        from drive_il.sim.highway import HighwayBackend

        return HighwayBackend(scenario)
    if scenario.backend is BackendKind.SUMO:
        from drive_il.sim.sumo import SumoBackend

        return SumoBackend(scenario)
    raise NotImplementedError(scenario.backend)


def check_scenario(scenario: Scenario) -> list[tuple[str, str]]:
    """Backend-specific problems ``(field, message)`` that the typed config alone cannot see."""
    if scenario.backend is BackendKind.HIGHWAY:
        from drive_il.sim.highway import check_road

        return check_road(scenario.road)
    if scenario.backend is BackendKind.SUMO:
        from drive_il.sim.sumo_net import check_sumo  # file checks only: libsumo is not imported

        return check_sumo(scenario.sumo)
    return []
