"""Faults: a simulator refusal ends one episode as an error and the job goes on, a run of them stops it,
and a bug is never turned into an error episode. Real SUMO and highway-env, no mocks of either."""

from __future__ import annotations

import itertools
from functools import partial
from pathlib import Path

import numpy as np
import pytest

from drive_il.errors import BackendError, TooManyErrors
from drive_il.evaluation.records import EpisodeRecord, Outcome, failed_at_reset
from drive_il.policies.autopilot import Autopilot
from drive_il.policies.base import Observes, Policy
from drive_il.policies.registry import policy_factory
from drive_il.recording.reader import episodes
from drive_il.rollout.collection import record_episodes
from drive_il.rollout.decision import Decision, Driver
from drive_il.rollout.faults import ErrorGuard, error_run
from drive_il.rollout.runner import run_episodes
from drive_il.scenarios import load_scenario
from drive_il.sim.actions import MetaAction


def test_error_run_counts_known_errors_through_an_index():
    flags = [True, True, None, True, True, True, False]
    assert error_run(flags, 0) == range(0, 2)
    assert error_run(flags, 4) == range(3, 6)
    assert error_run(flags, 2) == range(2, 2) and error_run(flags, 6) == range(6, 6)


def _record(seed: int, error: bool) -> EpisodeRecord:
    if error:
        return failed_at_reset("s", "p", seed, 1.0, BackendError(f"no gap for seed {seed}"))
    return EpisodeRecord(
        scenario="s", policy="p", seed=seed, decision_dt_s=1.0, outcome=Outcome.TIME_LIMIT,
        time_s=np.zeros(1), position_m=np.zeros((1, 2)), speed_mps=np.zeros(1),
        lane_segment=np.zeros(1, np.int32), lane_index=np.zeros(1, np.int32), ttc_s=np.zeros(1),
        offroad=np.zeros(1, bool), gap_ahead_m=np.full(1, np.inf), lane_offset=np.zeros(1),
        reward=np.zeros(0), decision_ms=np.zeros(0),
    )  # fmt: skip


def test_the_guard_stops_at_the_same_run_whatever_order_records_arrive_in():
    scenario = load_scenario("highway").model_copy(update={"max_consecutive_errors": 3})
    seeds = [10, 11, 12, 13, 14, 15]
    errors = {11, 13, 14, 15}  # the run 13, 14, 15 is the only one of three
    for order in itertools.permutations(seeds):
        guard, seen = ErrorGuard(scenario, seeds), []
        with pytest.raises(TooManyErrors) as info:
            for seed in order:
                seen.append(seed)
                guard(_record(seed, seed in errors))
        assert set(seen) >= {13, 14, 15} and "(seeds 13 to 15)" in str(info.value)
    guard = ErrorGuard(scenario, seeds)
    for seed in seeds:  # two in a row, then a completed episode: no stop
        guard(_record(seed, seed in {10, 11}))


@pytest.fixture
def broken_sumo(sumo_scenario_file, tmp_path: Path):
    """A SUMO scenario that loads (its files parse, the ego's route exists) but whose demand SUMO refuses."""
    path = sumo_scenario_file()
    routes = tmp_path / "road.rou.xml"
    routes.write_text(routes.read_text().replace('edges="AB BC"', 'edges="AB NOPE"'))
    return load_scenario(path)


def test_a_sumo_load_failure_ends_each_episode_as_an_error_and_the_job_goes_on(
    broken_sumo, sumo_scenario_file
):
    records = run_episodes(
        broken_sumo.model_copy(update={"max_consecutive_errors": 5}), policy_factory("autopilot"), [0, 1]
    )
    assert [r.outcome for r in records] == [Outcome.ERROR, Outcome.ERROR]
    assert (
        records[0].error
        == "BackendError: libsumo: Error: The edge 'NOPE' within the route 'main' is not known."
    )
    assert not records[0].started and records[0].steps == 0
    with pytest.raises(TooManyErrors) as info:
        run_episodes(
            broken_sumo.model_copy(update={"max_consecutive_errors": 2}),
            policy_factory("autopilot"),
            [0, 1, 2],
        )
    assert str(info.value).splitlines() == [
        f"{broken_sumo.source}: max_consecutive_errors: stopped after 2 error episodes in a row (seeds 0 to 1); "
        "the last: BackendError: libsumo: Error: The edge 'NOPE' within the route 'main' is not known."
    ]
    healthy = load_scenario(sumo_scenario_file())  # libsumo recovers: the next scenario drives
    (record,) = run_episodes(healthy, policy_factory("autopilot"), [0])
    assert record.outcome is not Outcome.ERROR and record.steps > 0


class Failing(Policy):
    """Idles, then at ``at_step`` raises ``exc``: a planner whose simulator clone failed, or a bug."""

    name = "failing"
    observes = Observes.SENSOR

    def __init__(self, exc: Exception, *, at_step: int = 2, on_seed: int | None = None) -> None:
        self.exc, self.at_step, self.on_seed = exc, at_step, on_seed
        self._step, self._seed = 0, None

    def reset(self, *, seed: int) -> None:
        self._step, self._seed = 0, seed

    def choose(self, observation) -> Decision:
        self._step += 1
        if self._step > self.at_step and self.on_seed in (None, self._seed):
            raise self.exc
        return Decision(action=MetaAction.IDLE, driver=Driver.STUDENT)


def _failing(exc: Exception, on_seed: int, scenario) -> Policy:
    return Failing(exc, on_seed=on_seed)


def _short_highway():
    s = load_scenario("highway")
    return s.model_copy(update={"road": s.road.model_copy(update={"duration_s": 5})})


def test_a_backend_error_at_a_step_ends_that_episode_with_its_reason(tmp_path: Path):
    scenario = _short_highway()
    factory = partial(_failing, BackendError("the clone could not be restored"), 1)
    chunks = record_episodes(scenario, factory, [0, 1, 2], tmp_path / "log.mcap", whole=True)
    records = chunks[0].records
    assert [r.outcome for r in records] == [Outcome.TIME_LIMIT, Outcome.ERROR, Outcome.TIME_LIMIT]
    assert records[1].error == "BackendError: the clone could not be restored" and records[1].steps == 2
    assert len(episodes(chunks[0].path)) == 3, "an episode cut short by the simulator is still logged"


def test_a_bug_in_a_policy_stops_the_job_and_never_becomes_an_error_episode():
    with pytest.raises(ZeroDivisionError):
        run_episodes(_short_highway(), partial(_failing, ZeroDivisionError("division by zero"), 0), [0, 1])


def test_a_policy_returning_a_wrong_action_is_a_bug_too():
    class Wrong(Autopilot):
        observes = Observes.SENSOR

        def choose(self, observation) -> Decision:
            return Decision(action="left", driver=Driver.STUDENT)

    with pytest.raises(TypeError):
        run_episodes(_short_highway(), lambda scenario: Wrong(), [0])
