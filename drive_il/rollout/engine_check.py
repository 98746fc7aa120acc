"""The fast highway-env engine's contract, checkable: every vehicle's state at every simulation step.

:func:`trace_episode` drives one episode on a scenario's backend and records, after each of
highway-env's simulation steps (not just each decision), every vehicle's position, heading,
speed and crashed flag as raw float64 bytes. Two engines agree when their traces are equal
byte for byte: that is what ``tests/sim/test_fast_engine.py`` and
``benchmarks/sim_throughput.py`` compare between ``engine: fast`` and ``engine: stock``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drive_il.config import Engine, Scenario
from drive_il.policies.base import Policy
from drive_il.rollout.episode import run_episode
from drive_il.sim.factory import make_backend


@dataclass(frozen=True)
class SimTrace:
    """One episode, simulation step by simulation step.

    Attributes:
        frames: per simulation step, the ``(N, 5)`` float64 array [x [m], y [m], heading [rad],
            speed [m/s], crashed] of every vehicle in highway-env's order, as bytes.
        decisions: decision steps driven.
    """

    frames: tuple[bytes, ...]
    decisions: int

    def first_difference(self, other: SimTrace) -> int | None:
        """Index of the first simulation step where the two differ (or one ends); None if identical."""
        for k, (a, b) in enumerate(zip(self.frames, other.frames, strict=False)):
            if a != b:
                return k
        if len(self.frames) != len(other.frames):
            return min(len(self.frames), len(other.frames))
        return None


def with_engine(scenario: Scenario, engine: Engine) -> Scenario:
    """``scenario`` on ``engine`` (highway-env scenarios only)."""
    return scenario.model_copy(update={"road": scenario.road.model_copy(update={"engine": engine})})


def trace_episode(scenario: Scenario, policy: Policy, seed: int) -> SimTrace:
    """Drive ``policy`` for one episode of ``scenario`` from ``seed``, recording every simulation step."""
    frames: list[bytes] = []

    def watch(backend) -> None:
        road = backend._env.road  # highway-env's road: a new one after every reset
        if "step" in road.__dict__:
            return
        step = type(road).step

        def traced(dt: float) -> None:
            step(road, dt)
            frames.append(
                np.array(
                    [[*v.position, v.heading, v.speed, float(v.crashed)] for v in road.vehicles], np.float64
                ).tobytes()
            )

        road.step = traced

    with make_backend(scenario) as backend:
        record = run_episode(backend, scenario, policy, seed, on_state=watch)
    return SimTrace(frames=tuple(frames), decisions=record.steps)
