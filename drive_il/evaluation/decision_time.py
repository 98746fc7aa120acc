"""Decision time: what one decision costs a policy, measured one way for the run report and the benchmark.

The runner times one ``act`` per decision, from the sensor array (or the world) to the action: a
student's features and safety veto included, the simulator excluded. :func:`time_decisions` has
every policy drive the same seeds in turn, episode by episode in this one process, so that machine
noise hits them alike and no other roll-out shares the cores: measured side by side on the 2-core
machines (with other jobs on them), 2 evaluation workers made the expert 1.7-4.3x and the student
1.3-2.5x slower per decision than a serial run. ``drive-il run`` and ``benchmarks/student_cost.py``
both call this.

A decision in the loop finds the caches as the simulator left them: inside the runner the student's
first call at a decision took 0.07-0.09 ms and the same call repeated at once 0.02 ms, and 200
back-to-back repeats of one recorded state (how the benchmark used to time it) 0.013-0.019 ms. No
decision made while driving costs that little, so nothing here repeats or warms up a call.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

from drive_il.config import Scenario
from drive_il.evaluation.metrics import Summary, summarize
from drive_il.policies.base import Policy
from drive_il.rollout.episode import run_episode
from drive_il.sim.factory import make_backend

DECISION_TIME_EPISODES = 5
"""Evaluation seeds the main job times the expert and the final student on (about 150 decisions each)."""


def time_decisions(
    scenario: Scenario, policies: Mapping[str, Policy], seeds: Iterable[int]
) -> dict[str, Summary]:
    """Each policy drives each seed in turn on one backend, serially; per policy, the summary of its episodes.

    Read ``decision_ms_mean`` / ``decision_ms_p95`` (the report's columns, computed the same way).
    """
    records: dict[str, list] = {name: [] for name in policies}
    with make_backend(scenario) as backend:
        for seed in seeds:
            for name, policy in policies.items():
                records[name].append(run_episode(backend, scenario, policy, int(seed)))
    return {name: summarize(recs) for name, recs in records.items()}


def decision_time_document(summaries: Mapping[str, Summary], seeds: Iterable[int]) -> dict:
    """The ``decision_time.json`` of a run folder: per policy, mean and p95 [ms] and the decisions timed."""
    return {
        "method": "serial, episode by episode, one timed act() per decision (drive_il.evaluation.decision_time)",
        "seeds": [int(s) for s in seeds],
        "policies": {
            name: {
                "decision_ms_mean": s.to_json()["decision_ms_mean"],
                "decision_ms_p95": s.to_json()["decision_ms_p95"],
                "decisions": s.steps,
            }
            for name, s in summaries.items()
        },
    }
