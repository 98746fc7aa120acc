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
6. Animated images of the final student's best and worst evaluation episodes; the report.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from drive_il.config import Scenario
from drive_il.evaluation.decision_time import DECISION_TIME_EPISODES, decision_time_document, time_decisions
from drive_il.evaluation.metrics import path_length_m, summarize
from drive_il.evaluation.records import EpisodeRecord, completed
from drive_il.learning.bc import train_student
from drive_il.learning.dagger import run_dagger
from drive_il.learning.students import Student, student_factory
from drive_il.policies.registry import policy_factory
from drive_il.recording.dataset import load_dataset
from drive_il.rollout.collection import record_episodes
from drive_il.rollout.episode import run_episode
from drive_il.rollout.executors import Executor, InProcess
from drive_il.rollout.runner import run_episodes
from drive_il.seed_plan import HOLDOUT_EPISODES, check_plan, main_job_plan
from drive_il.sim.factory import make_backend


def episode_rows(records: list[EpisodeRecord]) -> list[dict]:
    return [
        {
            "seed": r.seed,
            "collided": r.collided,
            "offroad": bool(r.offroad.any()),
            "mean_speed_mps": float(r.speed_mps.mean()),
            "progress_m": path_length_m(r.position_m),
            "return": float(r.reward.sum()),
            "min_ttc_s": float(r.ttc_s.min()),
            "steps": r.steps,
            "error": r.error,
        }
        for r in records
    ]


def evaluate(
    scenario: Scenario,
    factory,
    name: str,
    labels: int | None,
    seeds: list[int],
    out: Path,
    executor: Executor | None = None,
):
    records = run_episodes(scenario, factory, seeds, executor=executor)
    summary = summarize(records).to_json() | {"policy": name}
    (out / f"{name}.json").write_text(
        json.dumps(
            {"policy": name, "labels": labels, "summary": summary, "episodes": episode_rows(records)},
            indent=1,
        )
        + "\n"
    )
    return records


def animate(scenario: Scenario, student: Student, seed: int, path: Path) -> None:
    """Re-drive one evaluation episode (deterministic) and save it as an animated GIF."""
    import imageio.v3 as iio

    frames: list[np.ndarray] = []
    with make_backend(scenario) as backend:
        run_episode(backend, scenario, student, seed, on_state=lambda b: frames.append(b.render()))
    iio.imwrite(path, frames, duration=1000 / scenario.timing.decision_hz, loop=0)


def run_job(
    scenario: Scenario,
    out_dir: Path,
    *,
    executor: Executor | None = None,
    on_event: Callable[[str], None] = print,
) -> Path:
    """The whole job on one ``executor`` (default: this process), so that its workers start once."""
    executor = executor if executor is not None else InProcess()
    start = time.perf_counter()
    phases: dict[str, float] = {}

    def lap(phase: str, since: float) -> float:
        phases[phase] = time.perf_counter() - since
        on_event(f"{phase}: {phases[phase]:.0f} s")
        return time.perf_counter()

    cfg = scenario.dagger
    check_plan(main_job_plan(scenario.seeds, cfg), scenario.seeds, source=scenario.source)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "eval").mkdir(exist_ok=True)
    budget_episodes = [cfg.demo_episodes + k * cfg.episodes_per_round for k in range(cfg.rounds + 1)]
    total = budget_episodes[-1] + HOLDOUT_EPISODES
    demo_seeds = scenario.seeds.train.seeds(total)
    on_event(f"demonstrations: the expert drives {total} episodes ({executor})")
    demos = [
        c.path
        for c in record_episodes(
            scenario, policy_factory("expert"), demo_seeds, out_dir / "demos.mcap", executor=executor
        )
    ]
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
    )
    mark = lap("DAgger rounds", mark)
    bc_names = []
    for k, episodes in enumerate(budget_episodes):
        data = load_dataset(demos, seeds=set(demo_seeds[:episodes]))
        name = f"bc_{len(data)}"
        if k == 0:  # BC on the round-0 demonstrations is DAgger's round 0
            Student.load(out_dir / "policy_0").save(out_dir / name)
        else:
            train_student(data, scenario=scenario, name=name).save(out_dir / name)
        bc_names.append((name, len(data)))
        on_event(f"BC on the first {episodes} demonstrations: {len(data)} labels")

    mark = lap("BC at every budget", mark)
    seeds = scenario.seeds.eval.seeds(cfg.final_episodes)
    quick = seeds[: cfg.eval_episodes]  # intermediate budgets: fewer episodes, the same first seeds
    jobs = [("expert", policy_factory("expert"), None), ("autopilot", policy_factory("autopilot"), None)]
    jobs += [(name, student_factory(out_dir / name), labels) for name, labels in bc_names]
    jobs += [
        (
            f"dagger_round_{s.round}",
            student_factory(out_dir / f"policy_{s.round}"),
            s.labels,
        )
        for s in dagger.rounds
    ]
    final_records = None
    full = {"expert", bc_names[-1][0], f"dagger_round_{dagger.rounds[-1].round}"}  # what the findings rest on
    for name, factory, labels in jobs:
        records = evaluate(
            scenario, factory, name, labels, seeds if name in full else quick, out_dir / "eval", executor
        )
        s = summarize(records)
        on_event(f"evaluated {name}: {s.collision_rate:.1%} collisions, {s.mean_speed_mps:.1f} m/s")
        if name == f"dagger_round_{dagger.rounds[-1].round}":
            final_records = records
    mark = lap("evaluation", mark)
    final = dagger.students[-1]
    final_name = f"dagger_round_{dagger.rounds[-1].round}"
    timed = seeds[:DECISION_TIME_EPISODES]
    timing = time_decisions(
        scenario, {"expert": policy_factory("expert")(scenario), final_name: final}, timed
    )
    (out_dir / "decision_time.json").write_text(
        json.dumps(decision_time_document(timing, timed), indent=1) + "\n"
    )
    mark = lap("decision time", mark)
    ranked = sorted(completed(final_records), key=lambda r: (r.collided, -path_length_m(r.position_m)))
    animate(scenario, final, ranked[0].seed, out_dir / "eval" / f"{final_name}_best.gif")
    animate(scenario, final, ranked[-1].seed, out_dir / "eval" / f"{final_name}_worst.gif")

    (out_dir / "run.json").write_text(
        json.dumps(
            {
                "scenario": scenario.name,
                "scenario_hash": scenario.content_hash(),
                "action_space": scenario.action.space.value,
                "sensor": scenario.sensor.type.value,
                "eval_seeds": seeds,
                "label_budgets": [labels for _, labels in bc_names],
                "wall_time_s": time.perf_counter() - start,
                "phase_time_s": phases,
                "command": "drive-il run",
            },
            indent=1,
        )
        + "\n"
    )
    from drive_il.evaluation.run_report import write_report

    write_report(out_dir)
    on_event(f"done in {time.perf_counter() - start:.0f} s: {out_dir / 'report.html'}")
    return out_dir
