"""The main job, ``drive-il run``: demonstrations, BC, DAgger, evaluation of everyone, the report.

1. The expert drives the demonstrations (training seeds) into ``demos.mcap``: enough episodes
   for round 0 of DAgger, for BC at every DAgger label budget, and a held-out few whose states
   measure the realizability gap (how far the student's sensor can follow the expert at all).
2. DAgger (:mod:`.dagger`) from the first ``demo_episodes`` demonstrations.
3. BC at equal label budgets: trained on the first N demonstrations for each DAgger round's N,
   so the report compares the two at the same number of expert queries.
4. Every policy (expert, autopilot, each BC, each DAgger round) drives the first
   ``dagger.eval_episodes`` evaluation seeds, and the expert and the final BC and DAgger
   students the first ``dagger.final_eval_episodes``: seeds never used in training, shared, so
   that comparisons are paired; no takeover; per-episode numbers go to ``eval/``.
5. The expert's and the final student's decision time, measured alone (serially, episode by episode,
   :mod:`drive_il.evaluation.decision_time`): the pooled evaluations share the cores.
6. The report's episode clips (:mod:`.clips`): the final DAgger student's best and worst evaluation
   episodes, BC and DAgger on one seed, every crash of the final policies, each driven again into
   ``eval/clips_*.mcap`` and drawn from those logs; the report.
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from functools import partial
from pathlib import Path

from drive_il import __version__
from drive_il.config import DAggerConfig, Scenario
from drive_il.config_query import QueryMode
from drive_il.evaluation.decision_time import DECISION_TIME_EPISODES, decision_time_document, time_decisions
from drive_il.evaluation.metrics import episode_rows, summarize
from drive_il.evaluation.run_folder import Episode
from drive_il.evaluation.typed_json import parse
from drive_il.experts.on_sensor import NAME as EXPERT_ON_SENSOR
from drive_il.experts.on_sensor import plans_on_sensor
from drive_il.jobs import files
from drive_il.jobs.folder import JobFolder
from drive_il.learning.bc import train_student
from drive_il.learning.clips import Wanted, choose, record_clips
from drive_il.learning.dagger import agreement_on, run_dagger
from drive_il.learning.sensor_draws import with_sensor_draws
from drive_il.learning.students import Student, student_factory
from drive_il.policies.registry import policy_factory
from drive_il.provenance import command_line, source_commit
from drive_il.recording.dataset import load_dataset
from drive_il.rollout.collection import record_episodes
from drive_il.rollout.executors import Executor, InProcess
from drive_il.rollout.heartbeat import Heartbeat
from drive_il.rollout.runner import run_episodes
from drive_il.seed_plan import HOLDOUT_EPISODES, check_plan, main_job_plan


def evaluate(
    scenario: Scenario,
    factory,
    name: str,
    labels: int | None,
    seeds: list[int],
    out: Path,
    executor: Executor | None = None,
    on_event: Callable[[str], None] | None = None,
    *,
    networks: int | None = None,
) -> dict:
    """Drive ``seeds`` with the policy; write and return its ``eval/<name>.json`` document.

    ``networks``: a student's network count (an ensemble's members; None for the expert and the autopilot),
    so that the report tells the final students' ensembles (``student.final_ensemble``) from the others.
    """
    heartbeat = Heartbeat(on_event, f"evaluating {name}", len(seeds)) if on_event is not None else None
    records = run_episodes(scenario, factory, seeds, executor=executor, on_episode=heartbeat)
    summary = summarize(records).to_json() | {"policy": name}
    doc = {"policy": name, "labels": labels, "networks": networks, "summary": summary,
           "episodes": episode_rows(records)}  # fmt: skip
    files.write_json(out / f"{name}.json", doc)
    return doc


def _rows(path: Path) -> tuple[Episode, ...]:
    """The episodes of an ``eval/<name>.json`` this job wrote."""
    rows = json.loads(path.read_text())["episodes"]
    return tuple(parse(Episode, e, f"{path}: episodes[{i}]", renamed={"return": "episode_return"})
                 for i, e in enumerate(rows))  # fmt: skip


@dataclass(frozen=True)
class Evaluated:
    """A policy the main job evaluates: its report name, its factory, and for a student its labels and networks."""

    name: str
    factory: Callable
    labels: int | None = None
    networks: int | None = None


def run_job(
    scenario: Scenario,
    out_dir: Path,
    *,
    executor: Executor | None = None,
    on_event: Callable[[str], None] = print,
    resume: bool = False,
    force: bool = False,
) -> Path:
    """The whole job on one ``executor`` (default: this process), so that its workers start once.

    ``out_dir`` is claimed as a :class:`~drive_il.jobs.folder.JobFolder`: with ``resume`` every step a
    killed job finished (demonstrations, each DAgger round, each BC budget, each evaluation) is
    reused, and the job ends with the figures an uninterrupted one would have.
    """
    check_plan(main_job_plan(scenario.seeds, scenario.dagger), scenario.seeds, source=scenario.source)
    with JobFolder(
        out_dir,
        kind="run",
        scenario_hash=scenario.content_hash(),
        command=" ".join(sys.argv),
        resume=resume,
        force=force,
    ) as job:
        return _run(scenario, out_dir, job, executor if executor is not None else InProcess(), on_event)


def bc_round_episodes(cfg: DAggerConfig, decisions_per_episode: int) -> int:
    """Demonstrations that give BC one DAgger round's labels, so the two are compared at equal labels.

    Label-every-state DAgger labels each of its ``episodes_per_round`` roll-outs' states; a ``budget``
    round asks at most ``query_budget`` labels however many roll-outs it drives. ``uncertain`` and
    ``risky`` rounds ask a number known only afterwards: BC gets the most they can ask, every state.
    """
    if cfg.query is QueryMode.BUDGET and cfg.query_budget is not None:
        return math.ceil(cfg.query_budget / decisions_per_episode)
    return cfg.episodes_per_round


def _run(scenario: Scenario, out_dir: Path, job: JobFolder, executor: Executor, on_event) -> Path:
    start = time.perf_counter()
    phases: dict[str, float] = {}

    def lap(phase: str, since: float) -> float:
        phases[phase] = time.perf_counter() - since
        on_event(f"{phase}: {phases[phase]:.0f} s")
        return time.perf_counter()

    if job.resumed_steps:
        on_event(f"resuming {out_dir}: {job.resumed_steps} finished steps are reused")
    cfg = scenario.dagger
    (out_dir / "eval").mkdir(exist_ok=True)
    per_round = bc_round_episodes(cfg, scenario.timing.decisions_per_episode)
    budget_episodes = [cfg.demo_episodes + k * per_round for k in range(cfg.rounds + 1)]
    total = budget_episodes[-1] + HOLDOUT_EPISODES
    demo_seeds = scenario.seeds.train.seeds(total)
    if (done := job.done("demonstrations")) is not None:
        demos = [out_dir / p for p in done["logs"]]
    else:
        on_event(f"demonstrations: the expert drives {total} episodes ({executor})")
        chunks = record_episodes(
            scenario, policy_factory("expert"), demo_seeds, out_dir / "demos.mcap", executor=executor,
            on_episode=Heartbeat(on_event, "demonstrations", total),
        )  # fmt: skip
        demos = [c.path for c in chunks]
        job.complete("demonstrations", outputs=demos, data={"logs": [job.relative(p) for p in demos]})
    holdout = load_dataset(demos, seeds=set(demo_seeds[budget_episodes[-1] :]))
    mark = lap("demonstrations", start)

    dagger = run_dagger(
        scenario,
        out_dir=out_dir,
        demos=demos,
        demo_seeds=set(demo_seeds[: cfg.demo_episodes]),
        holdout=holdout,
        executor=executor,
        on_event=on_event,
        job=job,
    )
    mark = lap("DAgger rounds", mark)
    bc_names = []
    for k, episodes in enumerate(budget_episodes):
        step = f"bc_budget_{k}"
        if (done := job.done(step)) is None:
            seeds = set(demo_seeds[:episodes])
            data = load_dataset(demos, seeds=seeds)
            name = f"bc_{len(data)}"
            if k == 0:  # BC on the round-0 demonstrations is DAgger's round 0
                Student.load(out_dir / "policy_0").save(out_dir / name)
            else:
                fit = scenario.for_final_students() if k == len(budget_episodes) - 1 else scenario
                seen = with_sensor_draws(data, partial(load_dataset, demos, seeds=seeds), fit)
                train_student(seen, scenario=fit, name=name).save(out_dir / name)
            done = {"name": name, "labels": len(data)}
            job.complete(step, outputs=[out_dir / name], data=done)
            on_event(f"BC on the first {episodes} demonstrations: {len(data)} labels")
        bc_names.append((done["name"], done["labels"]))

    # The realizability gap of BC at every budget: its agreement with the expert on the held-out
    # expert states (a forward pass over a few hundred states per student: cheap, and redone on resume).
    held_out = [
        {"policy": name, "labels": labels, "holdout_states": len(holdout),
         "agreement_on_expert": files.json_safe(agreement_on(Student.load(out_dir / name), holdout, scenario))}
        for name, labels in bc_names
    ]  # fmt: skip
    mark = lap("BC at every budget", mark)
    seeds = scenario.seeds.eval.seeds(cfg.final_episodes)
    quick = seeds[: cfg.eval_episodes]  # intermediate budgets: fewer episodes, the same first seeds
    final_name = f"dagger_round_{dagger.rounds[-1].round}"
    students = [(name, out_dir / name, labels) for name, labels in bc_names]
    students += [(f"dagger_round_{s.round}", out_dir / f"policy_{s.round}", s.labels) for s in dagger.rounds]
    jobs = [
        Evaluated("expert", policy_factory("expert")),
        Evaluated("autopilot", policy_factory("autopilot")),
    ]
    if plans_on_sensor(scenario):  # the realizability gap from the expert's side, on the quick seeds (cheap)
        jobs.append(Evaluated(EXPERT_ON_SENSOR, policy_factory(EXPERT_ON_SENSOR)))
    jobs += [
        Evaluated(name, student_factory(folder), labels, len(Student.load(folder).members))
        for name, folder, labels in students
    ]
    full = {"expert", bc_names[-1][0], final_name}  # what the findings rest on
    evaluations = {}
    for e in jobs:
        name = e.name
        step, path = f"eval_{name}", out_dir / "eval" / f"{name}.json"
        if job.done(step) is None:
            doc = evaluate(
                scenario, e.factory, name, e.labels, seeds if name in full else quick, out_dir / "eval", executor,
                on_event, networks=e.networks,
            )  # fmt: skip
            job.complete(step, outputs=[path])
            s = doc["summary"]
            on_event(f"evaluated {name}: {s['collision_rate']:.1%} collisions, {s['mean_speed_mps']:.1f} m/s")
        evaluations[name] = path
    mark = lap("evaluation", mark)
    final = dagger.students[-1]
    timed = seeds[:DECISION_TIME_EPISODES]
    timing_path = out_dir / "decision_time.json"
    if job.done("decision_time") is None:
        timing = time_decisions(
            scenario, {"expert": policy_factory("expert")(scenario), final_name: final}, timed
        )
        files.write_json(timing_path, decision_time_document(timing, timed))
        job.complete("decision_time", outputs=[timing_path])
    mark = lap("decision time", mark)
    if (done := job.done("clips")) is None:
        rows = {name: _rows(evaluations[name]) for name in full}
        factories = {e.name: e.factory for e in jobs}
        wanted = {name: Wanted(name, factories[name], rows[name]) for name in full}
        chosen = choose(wanted[final_name], wanted[bc_names[-1][0]], [wanted["expert"]])
        clips = record_clips(scenario, out_dir, chosen, list(wanted.values()), executor)
        done = {"clips": [asdict(c) for c in clips]}
        job.complete("clips", outputs=[out_dir / c.path for c in clips], data=done)
    mark = lap("clips", mark)

    files.write_json(
        out_dir / "run.json",
        {
            "scenario": scenario.name,
            "scenario_hash": scenario.content_hash(),
            "action_space": scenario.action.space.value,
            "sensor": scenario.sensor.type.value,
            "eval_seeds": seeds,
            "label_budgets": [labels for _, labels in bc_names],
            "wall_time_s": time.perf_counter() - start,
            "phase_time_s": phases,
            "resumed_steps": job.resumed_steps,
            "command": command_line(),
            "commit": source_commit(),
            "version": __version__,
            # the report reads these and nothing else in the folder
            "evaluations": [job.relative(p) for p in evaluations.values()],
            "clips": done["clips"],
            "rounds": "rounds.json",
            "decision_time": job.relative(timing_path),
            "realizability": held_out,
        },
    )
    from drive_il.evaluation.run_report import write_report

    write_report(out_dir)
    lap("report", mark)  # printed only: run.json is written before the report that reads it
    on_event(f"done in {time.perf_counter() - start:.0f} s: {out_dir / 'report.html'}")
    return out_dir
