"""DAgger with expert takeover, follow-the-leader, top to bottom.

Round 0 is pure expert (beta = 1): demonstrations, and the BC student trained on them.
Each later round k:

1. the current student drives, mixed with the expert (beta_k, per step) and overruled by
   the takeover gate (:mod:`.gates`) when the situation turns unsafe;
2. the expert labels *every* visited state - the states of the student's own distribution
   d^pi, which BC never sees - and each expert query counts towards the label budget n
   (with ``dagger.query`` other than ``all``, only the states its rule picks and those the expert
   drove: :mod:`.queries`, :mod:`.mixed`; the others are logged unlabelled and not aggregated);
3. the roll-outs go to ``round_k.mcap``; the student is retrained on all rounds so far
   (follow-the-leader: the minimiser of the summed losses), read back from the logs;
4. per-round numbers go to ``rounds.json``: labels, takeovers per minute, expert share,
   agreement with the expert on the student's own states (the quantity DAgger drives
   down), agreement on held-out expert states (the sensor's ceiling), validation loss.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Collection, Sequence
from dataclasses import asdict, dataclass, replace
from functools import partial
from pathlib import Path

import numpy as np

from drive_il.config import BetaSchedule, LabelMode, Scenario
from drive_il.evaluation.records import EpisodeRecord, completed
from drive_il.jobs import files
from drive_il.jobs.folder import JobFolder
from drive_il.learning.bc import Objective, TrainResult, agreement, targets_of, train_student
from drive_il.learning.mixed import (  # noqa: F401  (re-exported: the driver lived here)
    AGREEMENT_TOLERANCE,
    MIXING_STREAM,
    MixedDriver,
    actions_agree,
    make_mixed,
)
from drive_il.learning.queries import round_rule
from drive_il.learning.sensor_draws import with_sensor_draws
from drive_il.learning.students import Student, StudentFiles
from drive_il.recording.dataset import Dataset, SensorDraw, load_dataset
from drive_il.rollout.collection import record_episodes
from drive_il.rollout.decision import Tally
from drive_il.rollout.executors import Executor
from drive_il.seed_plan import check_plan, dagger_rollouts, demonstrations, round_seeds
from drive_il.sim.actions import ActionSpace


def beta_for(round_index: int, schedule: BetaSchedule, *, rounds: int, decay: float) -> float:
    """Probability that the expert drives a step in ``round_index`` (1 in round 0)."""
    if round_index == 0:
        return 1.0
    if schedule is BetaSchedule.ZERO:
        return 0.0
    if schedule is BetaSchedule.LINEAR:
        return max(0.0, 1.0 - round_index / rounds)
    return decay**round_index


@dataclass(frozen=True)
class Learner:
    """What a DAgger variant changes in the loop: who drives the roll-outs and what the student minimises.

    ``driver(student, beta)`` is a picklable policy factory; ``objective`` None is the
    likelihood (FTL on the aggregated labels). AggreVaTe is the one variant so far.
    """

    name: str
    driver: Callable[[StudentFiles, float], Callable]
    objective: Objective | None = None


@dataclass(frozen=True)
class RoundStats:
    round: int
    beta: float
    labels: int
    episodes: int
    takeovers_per_min: float
    expert_share: float
    agreement_on_own: float | None
    agreement_on_expert: float
    val_loss: float
    train_samples: int
    collisions: int
    rollout_steps: int = 0
    """Simulator steps on clones (AggreVaTe's roll-outs): the price of its cost-to-go labels."""
    errors: int = 0
    """Roll-outs the simulator refused (error episodes): neither safe nor collisions."""
    takeovers: int = 0
    """Times the gate gave the expert the wheel (``takeovers_per_min`` is this over ``driven_min``)."""
    takeovers_predicted_collision: int = 0
    takeovers_low_ttc: int = 0
    takeovers_disagreement_in_risk: int = 0
    """The takeovers by trigger (the gate's reason when it took the wheel); they sum to ``takeovers``."""
    driven_min: float = 0.0
    """Simulated minutes the round's roll-outs drove [min]: the exposure of the takeover rate."""
    steps: int = 0
    """Decisions in the round's roll-outs (``agreement_on_own`` is over those the expert labelled)."""
    holdout_states: int = 0
    """Held-out expert states ``agreement_on_expert`` is over (0: measured on the validation split)."""
    visited_states: int = 0
    """States the round's roll-outs visited (the student's own distribution d^pi, and the expert's turns)."""
    expert_labels: int = 0
    """Labels this round added to the aggregate (every visited state; takeover states only for HG-DAgger;
    the states the query rule picked and those the expert drove with ``dagger.query``); ``labels`` is the
    running total."""
    expert_s: float = 0.0
    """Wall time the round's roll-outs spent deciding [s]: the expert at every state it was asked (and the
    student's proposal, ~0.05 ms of a ~10 ms decision). With ``labels``, the budget's currency."""
    queries: int = 0
    """Expert calls the round's driver counted (its tally): equals ``expert_labels`` for DAgger's driver."""
    query_entropy_nats: float = math.nan
    """The round's query rule's entropy threshold [nats] (``budget``: calibrated; NaN: no rule or ``risky``)."""


@dataclass(frozen=True)
class DaggerResult:
    students: list[Student]
    rounds: list[RoundStats]
    logs: list[Path]


def agreement_on(student: Student, data: Dataset, scenario: Scenario) -> float:
    """Share of ``data``'s states where the student's action (safety veto included) equals the expert's label."""
    if len(data) == 0:
        return math.nan
    if scenario.action.space is ActionSpace.DISCRETE_META:
        chosen = student.decisions(data.observations, data.history)
        return float((chosen == data.label_meta).mean())
    outputs = student.forward(data.observations, data.history)
    return agreement(outputs, targets_of(data, scenario), scenario.action.space)


def aggregate(
    demos: list[Path],
    rounds: list[Path],
    scenario: Scenario,
    mode: LabelMode = LabelMode.ALL,
    demo_seeds: Collection[int] | None = None,
    *,
    sensor_draw: SensorDraw | None = None,
) -> Dataset:
    """DAgger's aggregate, what round K trains on: the demonstrations (those of ``demo_seeds``, all when
    None), plus every round log's labels (the takeover segments only, for HG-DAgger's ``takeover-only``).

    Public so that a learner from outside drive-il trains on exactly the data DAgger did: pass a run's
    ``demos_part*.mcap`` and :func:`round_logs` of its folder. ``sensor_draw``: the same rows, observed
    through that draw of the sensor (:func:`~drive_il.learning.sensor_draws.with_sensor_draws`).
    """
    world = scenario.world_hash()
    parts = [load_dataset(demos, world_hash=world, seeds=demo_seeds, sensor_draw=sensor_draw)]
    expert_only = True if mode is LabelMode.TAKEOVER_ONLY else None
    parts += [
        load_dataset([p], world_hash=world, expert_drove=expert_only, sensor_draw=sensor_draw) for p in rounds
    ]
    return Dataset.concatenate(parts)


def round_logs(folder: Path) -> list[Path]:
    """A DAgger folder's round logs (``round_K_part*.mcap``) in round order, then part order (round 10
    after round 9, where sorting the names as text would put it after round 1)."""

    def key(path: Path) -> tuple[int, str]:
        head = path.name.removeprefix("round_").split("_", 1)[0].split(".", 1)[0]
        return (int(head) if head.isdigit() else -1, path.name)

    return sorted((p for p in Path(folder).glob("round_*.mcap") if key(p)[0] >= 0), key=key)


def run_dagger(
    scenario: Scenario,
    *,
    out_dir: Path,
    demos: list[Path],
    demo_seeds: Collection[int] | None = None,
    holdout: Dataset | None = None,
    executor: Executor | None = None,
    on_event: Callable[[str], None] = lambda message: None,
    learner: Learner | None = None,
    job: JobFolder | None = None,
) -> DaggerResult:
    """Rounds 0..K of DAgger from the expert demonstrations in ``demos`` (see module docstring).

    ``executor``: where the rounds' roll-outs run (one part file per worker; default: this process).
    ``job``: the claimed output folder; every round it records as finished (its student, its logs and
    its numbers) is reused, the first unfinished one is driven again from its start.
    """
    cfg = scenario.dagger
    rollouts = dagger_rollouts(scenario.seeds, cfg)
    demo_data = aggregate(demos, [], scenario, cfg.label, demo_seeds)
    check_plan(
        [demonstrations(np.unique(demo_data.seed).tolist()), rollouts], scenario.seeds, source=scenario.source
    )
    out_dir.mkdir(parents=True, exist_ok=True)
    objective = learner.objective if learner is not None else None
    rounds: list[Path] = []
    students: list[Student] = []
    stats: list[RoundStats] = []
    last_logs = list(demos)  # the states the budget rule calibrates its threshold on: the last round's
    for k in range(cfg.rounds + 1):
        step = f"dagger_round_{k}"
        if job is not None and (done := job.done(step)) is not None:
            rounds += [out_dir / p for p in done["logs"]]
            last_logs = [out_dir / p for p in done["logs"]] or last_logs
            students.append(Student.load(out_dir / f"policy_{k}"))
            stats.append(RoundStats(**done["stats"]))
            on_event(f"round {k}: finished before, reused")
            continue
        # HG-DAgger learns from takeovers only: random beta-mixing would add expert steps that are not.
        beta = (
            0.0
            if cfg.label is LabelMode.TAKEOVER_ONLY and k > 0
            else beta_for(k, cfg.beta, rounds=cfg.rounds, decay=cfg.beta_decay)
        )
        chunks, rule = None, None
        if k > 0:
            seeds = round_seeds(rollouts, k, cfg.episodes_per_round)
            student = StudentFiles.read(out_dir / f"policy_{k - 1}")
            rule = round_rule(scenario, student, last_logs)
            factory = (
                learner.driver(student, beta)
                if learner is not None
                else partial(make_mixed, student, beta, rule=rule)
            )
            chunks = record_episodes(
                scenario, factory, seeds, out_dir / f"round_{k}.mcap", executor=executor, round_=k, beta=beta
            )
            rounds += [c.path for c in chunks]
            last_logs = [c.path for c in chunks]
        data = demo_data if k == 0 else aggregate(demos, rounds, scenario, cfg.label, demo_seeds)
        fit = scenario.for_final_students() if k == cfg.rounds else scenario
        seen = with_sensor_draws(
            data, partial(aggregate, demos, rounds, scenario, cfg.label, demo_seeds), fit
        )
        result = train_student(seen, scenario=fit, name=f"dagger_round_{k}", objective=objective)
        result.save(out_dir / f"policy_{k}")
        stats.append(_stats(k, beta, data, result, holdout, scenario, chunks))
        if k > 0:  # the round's own share of the aggregate: the labels it asked the expert for
            stats[-1] = replace(stats[-1], expert_labels=stats[-1].labels - stats[-2].labels)
        if rule is not None:
            stats[-1] = replace(stats[-1], query_entropy_nats=rule.entropy_nats)
        students.append(result.student)
        files.write_json(out_dir / "rounds.json", [files.json_safe(asdict(s)) for s in stats])
        if job is not None:
            logs = [c.path for c in chunks] if chunks else []
            job.complete(
                step,
                outputs=[out_dir / f"policy_{k}", *logs],
                data={"stats": files.json_safe(asdict(stats[-1])), "logs": [job.relative(p) for p in logs]},
            )
        on_event(_round_message(stats[-1], result, len(data)))
    return DaggerResult(students=students, rounds=stats, logs=[*demos, *rounds])


def _round_message(s: RoundStats, result: TrainResult, labels: int) -> str:
    if s.round == 0:
        return f"round 0: BC on {labels} expert labels, validation agreement {result.val_agreement:.1%}"
    asked = (
        f" ({s.expert_labels} of its {s.visited_states} aggregated)"
        if s.expert_labels < s.visited_states
        else ""
    )
    return (
        f"round {s.round}: beta {s.beta:.2f}, {s.takeovers_per_min:.1f} takeovers/min, expert drove "
        f"{s.expert_share:.0%}, student agreed with the expert on {s.agreement_on_own:.0%} of its own states"
        f"{asked}, {labels} labels"
    )


def _stats(
    k: int,
    beta: float,
    data: Dataset,
    result: TrainResult,
    holdout: Dataset | None,
    scenario: Scenario,
    chunks: list | None = None,
) -> RoundStats:
    """One round's numbers; ``chunks`` are its roll-outs (None for round 0, the demonstrations)."""
    on_expert = (
        agreement_on(result.student, holdout, scenario) if holdout is not None else result.val_agreement
    )
    common = dict(
        round=k,
        beta=beta,
        labels=len(data),
        agreement_on_expert=on_expert,
        val_loss=result.val_loss,
        train_samples=result.train_samples,
        holdout_states=len(holdout) if holdout is not None else 0,
    )
    if chunks is None:
        return RoundStats(**common, episodes=len(data.episodes), takeovers_per_min=0.0, expert_share=1.0,
                          agreement_on_own=None, collisions=0, visited_states=len(data),
                          expert_labels=len(data))  # fmt: skip
    records = [r for c in chunks for r in c.records]
    tally = sum((c.tally for c in chunks), Tally())
    steps = max(tally.steps, 1)
    driven_min = sum(float(r.time_s[-1] - r.time_s[0]) for r in records) / 60
    minutes = max(driven_min, 1e-9)
    return RoundStats(
        **common,
        episodes=len(records),
        takeovers_per_min=tally.takeovers / minutes,
        expert_share=tally.expert_steps / steps,
        agreement_on_own=tally.agreements / max(tally.queries or tally.steps, 1),
        collisions=sum(r.collided for r in records),
        rollout_steps=tally.rollout_steps,
        errors=len(records) - len(completed(records)),
        takeovers=tally.takeovers,
        takeovers_predicted_collision=tally.takeovers_predicted_collision,
        takeovers_low_ttc=tally.takeovers_low_ttc,
        takeovers_disagreement_in_risk=tally.takeovers_disagreement_in_risk,
        driven_min=driven_min,
        steps=tally.steps,
        visited_states=tally.steps,
        expert_s=decision_seconds(records),
        queries=tally.queries,
    )


def decision_seconds(records: Sequence[EpisodeRecord]) -> float:
    """Summed decision time of ``records`` [s] (NaN steps, where the simulator decided, count 0)."""
    return float(sum(np.nansum(r.decision_ms) for r in records) / 1e3)
