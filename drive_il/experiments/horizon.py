"""The horizon experiment: how J(expert) - J(student) grows with the episode horizon, for BC and DAgger.

The theory (lecture sections 1 and 2): with n labels, BC's gap can grow like H^2 (an early
mistake leaves d^{pi*} and costs the rest of the episode), DAgger's like H times sup|A*|, how
much one mistake costs when the expert recovers from it. At each horizon H (decisions per
episode; the scenario's ``road.duration_s`` is set to H / decision_hz on a validated copy):

1. the expert drives ceil(n / H) demonstrations; BC trains on them (n labels);
2. DAgger starts from the first of those demonstrations and runs ``rounds`` rounds whose
   episodes make up the rest (about half the budget): the same number of H-step episodes, each
   labelled at every state, so both see n labels but for the steps a crashed DAgger roll-out
   never reached (the exact counts are in ``horizon.json``);
3. the expert, BC and the last DAgger student drive the same evaluation seeds; J is the mean
   task cost of :mod:`drive_il.learning.cost` (the scenario's ``cost:`` section, each decision
   in [0, 1), a collision costing 1 for every decision left; horizon.json files written before
   that section existed priced 1 - reward instead), and the gap is J(student) - J(expert) (costs, so the sign is that of
   the lecture's J(pi*) - J(pi) for rewards);
4. sup|A*| is estimated at states the BC student visits: Q_N(s, a) for every action by
   clone-and-expert roll-outs (:func:`drive_il.learning.aggrevate.cost_to_go`), A* = Q_N - Q_N(s, pi*(s)).

The exponent k of gap ~ c H^k is the slope of a least-squares line through (log H, log gap);
its 95% interval comes from resampling evaluation episodes (with replacement, per policy and
H). Replicates where a gap is not positive drop that H (log undefined) and are counted.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np
from pydantic import ValidationError

from drive_il.config import Scenario
from drive_il.config_seeds import SeedRange
from drive_il.errors import ConfigError, Problem
from drive_il.evaluation.records import completed
from drive_il.experiments.horizon_fit import POLICIES, bootstrap_exponent, plot
from drive_il.experts.factory import make_expert
from drive_il.jobs import files
from drive_il.jobs.folder import JobFolder
from drive_il.learning.aggrevate import cost_to_go
from drive_il.learning.bc import train_student
from drive_il.learning.cost import episode_cost
from drive_il.learning.dagger import run_dagger
from drive_il.learning.students import Student, student_factory
from drive_il.policies.registry import policy_factory
from drive_il.recording.dataset import load_dataset
from drive_il.rollout.collection import record_episodes
from drive_il.rollout.episode import run_episode
from drive_il.rollout.executors import Executor
from drive_il.rollout.runner import run_episodes
from drive_il.seed_plan import SeedUse, check_plan, dagger_rollouts, first
from drive_il.sim.actions import Action, MetaAction
from drive_il.sim.factory import make_backend


def with_horizon(scenario: Scenario, horizon_steps: int) -> Scenario:
    """A validated copy of ``scenario`` whose episodes last ``horizon_steps`` decisions."""
    document = scenario.model_dump(mode="json")
    document["road"]["duration_s"] = horizon_steps / scenario.road.decision_hz
    try:
        return Scenario.model_validate(document)
    except ValidationError as exc:
        first = exc.errors()[0]
        field = ".".join(str(p) for p in first["loc"])
        raise ConfigError(
            [
                Problem(
                    "--horizons",
                    "",
                    f"H={horizon_steps}: {field}: {first['msg'].removeprefix('Value error, ')}",
                )
            ]
        ) from None


def horizon_budget(labels: int, h: int, rounds: int) -> tuple[int, int, int]:
    """(demonstrations, DAgger episodes per round, DAgger's round-0 demonstrations) for ``labels`` at H=``h``.

    BC gets ceil(labels / h) demonstrations; DAgger starts from the first of them and its rounds
    make up about half the budget.
    """
    demo_episodes = math.ceil(labels / h)
    per_round = max(1, demo_episodes // (2 * rounds))
    dagger_demos = demo_episodes - rounds * per_round
    if dagger_demos < 1:
        raise ConfigError(
            [
                Problem(
                    "--labels",
                    "",
                    f"{labels} labels at H={h} do not cover demonstrations and {rounds} rounds",
                )
            ]
        )
    return demo_episodes, per_round, dagger_demos


def horizon_plan(scenario: Scenario, h: int, *, labels: int, rounds: int, eval_episodes: int,
                 advantage_episodes: int) -> tuple[SeedUse, ...]:  # fmt: skip
    """The seeds the experiment drives at H=``h``: demonstrations, DAgger's roll-outs, evaluations."""
    demo_episodes, per_round, _ = horizon_budget(labels, h, rounds)
    dagger = scenario.dagger.model_copy(update={"rounds": rounds, "episodes_per_round": per_round})
    return (
        first(scenario.seeds, "train", demo_episodes, "demonstrations", f"--labels / H at H={h}"),
        replace(dagger_rollouts(scenario.seeds, dagger), sized_by=f"--rounds and --labels at H={h}"),
        first(scenario.seeds, "eval", max(eval_episodes, advantage_episodes), "evaluations",
              "--eval-episodes, --advantage-episodes"),
    )  # fmt: skip


def check_options(scenario: Scenario, *, horizons: Sequence[int], labels: int, rounds: int,
                  eval_episodes: int, advantage_episodes: int) -> None:  # fmt: skip
    """Refuse, before anything runs, options the experiment cannot run with: one line each."""
    if scenario.road is None:
        raise ConfigError(
            [
                Problem(
                    scenario.source,
                    "backend",
                    "experiment horizon needs a highway-env scenario: on SUMO every sup|A*| probe "
                    "re-simulates its episode from the seed (drive_il/sim/sumo.py), hours per horizon",
                )
            ]
        )
    for name, value, least in (("--rounds", rounds, 1), ("--eval-episodes", eval_episodes, 1),
                               ("--advantage-episodes", advantage_episodes, 0)):  # fmt: skip
        if value < least:
            raise ConfigError([Problem(name, "", f"must be at least {least}, got {value}")])
    if len(horizons) < 2 or min(horizons) < 2:
        raise ConfigError([Problem("--horizons", "", "give at least two horizons of 2 or more decisions")])
    for h in horizons:
        with_horizon(scenario, h)
    if labels < 2 * max(horizons):
        raise ConfigError(
            [Problem("--labels", "", f"{labels} labels is less than two episodes of H={max(horizons)}")]
        )
    for h in horizons:
        plan = horizon_plan(scenario, h, labels=labels, rounds=rounds, eval_episodes=eval_episodes,
                            advantage_episodes=advantage_episodes)  # fmt: skip
        check_plan(plan, scenario.seeds, source=scenario.source)


STEERING_PROBES = 5
"""Steering angles, evenly spread over the scenario's range, that sup|A*| probes in continuous control
(with the expert's own action: A* is measured against it)."""


def probe_actions(scenario: Scenario, expert_action: Action) -> tuple[list[Action], int]:
    """The first actions whose cost-to-go sup|A*| compares, and the index of the expert's among them.

    Meta-actions: all five, the expert's at its value. Continuous: the expert's action first, then
    :data:`STEERING_PROBES` steering angles over the scenario's range (its acceleration kept): a grid
    over the action space, so the sup is over the space, not near the expert only.
    """
    if isinstance(expert_action, MetaAction):
        return list(MetaAction), int(expert_action)
    low, high = scenario.action.steering_range_rad
    grid = [replace(expert_action, steering_rad=float(a)) for a in np.linspace(low, high, STEERING_PROBES)]
    return [expert_action, *grid], 0


def advantage_range(
    scenario: Scenario, student: Student, seeds: Sequence[int], *, every_steps: int, rollout_steps: int
) -> dict:
    """sup |A*| over sampled (s, a): Q_N by clone roll-outs at every ``every_steps``-th state the student visits."""
    expert, samples = make_expert(scenario), []

    def probe(backend) -> None:
        world = backend.world()
        last = world.step >= scenario.road.decisions_per_episode
        if world.step % every_steps or last or world.vehicles.crashed[0]:
            return
        actions, own = probe_actions(scenario, expert.act(world))
        costs, _ = cost_to_go(backend, expert, scenario, steps=rollout_steps, actions=actions)
        samples.append(costs - costs[own])

    with make_backend(scenario) as backend:
        for seed in seeds:
            run_episode(backend, scenario, student, seed, on_state=probe)
    adv = np.abs(np.asarray(samples)) if samples else np.zeros((0, 1))
    return {
        "states": len(samples),
        "rollout_steps": rollout_steps,
        "actions_probed": adv.shape[1] if len(adv) else 0,
        "sup_abs_advantage": float(adv.max()) if len(adv) else None,
        "p90_abs_advantage": float(np.percentile(adv.max(axis=1), 90)) if len(adv) else None,
        "mean_max_abs_advantage": float(adv.max(axis=1).mean()) if len(adv) else None,
    }


def replicate_scenario(scenario: Scenario, replicate: int, replicates: int) -> Scenario:
    """Training replicate ``replicate`` of ``replicates``: its own slice of the training seeds and its own
    network seed, so that replicates differ in the demonstrations, DAgger's roll-outs and the weights."""
    if replicates == 1:
        return scenario
    train = scenario.seeds.train
    size = train.count // replicates
    seeds = scenario.seeds.model_copy(
        update={"train": SeedRange(start=train.start + replicate * size, count=size)}
    )
    student = scenario.student.model_copy(update={"seed": scenario.student.seed + replicate})
    return scenario.model_copy(update={"seeds": seeds, "student": student})


def run_horizon(
    scenario: Scenario,
    *,
    horizons: Sequence[int],
    out_dir: Path,
    labels: int,
    rounds: int = 2,
    eval_episodes: int = 20,
    advantage_episodes: int = 2,
    advantage_every_steps: int = 5,
    advantage_rollout_steps: int = 8,
    train_seeds: int = 1,
    executor: Executor | None = None,
    seed: int = 0,
    on_event: Callable[[str], None] = lambda message: None,
    job: JobFolder | None = None,
) -> dict:
    """The experiment at every H in ``horizons``; writes ``horizon.json`` and ``horizon.png``.

    ``train_seeds`` K: BC and DAgger are trained K times at every H, on disjoint slices of the
    training seeds (:func:`replicate_scenario`), and the intervals resample them.
    ``job``: the claimed output folder; an H it records as finished is reused (``--resume``).
    """
    check_options(scenario, horizons=horizons, labels=labels, rounds=rounds, eval_episodes=eval_episodes,
                  advantage_episodes=advantage_episodes)  # fmt: skip
    if train_seeds < 1:
        raise ConfigError([Problem("--train-seeds", "", f"must be at least 1, got {train_seeds}")])
    for r in range(train_seeds):
        check_options(replicate_scenario(scenario, r, train_seeds), horizons=horizons, labels=labels,
                      rounds=rounds, eval_episodes=eval_episodes, advantage_episodes=advantage_episodes)  # fmt: skip
    out_dir.mkdir(parents=True, exist_ok=True)
    per_h, costs = [], {p: [] for p in ("expert", *POLICIES)}
    for h in horizons:
        if job is not None and (done := job.done(f"H{h}")) is not None:
            row, h_costs = done["row"], {p: np.asarray(c) for p, c in done["costs"].items()}
        else:
            row, h_costs = _replicated_horizon(
                scenario, h, out_dir=out_dir / f"H{h}", labels=labels, rounds=rounds,
                eval_episodes=eval_episodes, executor=executor, train_seeds=train_seeds,
            )  # fmt: skip
            at_h = with_horizon(scenario, h)
            row["advantage"] = advantage_range(
                at_h,
                Student.load(_run_dir(out_dir / f"H{h}", 0, train_seeds) / "bc", scenario=at_h),
                at_h.seeds.eval.seeds(advantage_episodes),
                every_steps=advantage_every_steps,
                rollout_steps=advantage_rollout_steps,
            )
            if job is not None:
                costs_json = {p: c.tolist() for p, c in h_costs.items()}
                job.complete(f"H{h}", outputs=[out_dir / f"H{h}"], data={"row": row, "costs": costs_json})
        for p, c in h_costs.items():
            costs[p].append(c)
        per_h.append(row)
        on_event(
            f"H={h}: J expert {row['J']['expert']:.2f}, BC gap {row['gap']['bc']:.2f}, "
            f"DAgger gap {row['gap']['dagger']:.2f}, sup|A*| {_two_places(row['advantage']['sup_abs_advantage'])}"
        )
    rng = np.random.default_rng(seed)
    fits = {p: bootstrap_exponent(horizons, costs[p], costs["expert"], rng=rng) for p in POLICIES}
    result = {
        "scenario": scenario.name,
        "horizons": list(horizons),
        "label_budget": labels,
        "training_seeds": train_seeds,
        "eval_episodes": eval_episodes,
        "cost": "sum over H decisions of the task cost (the scenario's cost: section, each step in [0, 1)), a collision costing 1 per decision left (learning/cost.py)",
        "gap": "J(student) - J(expert) in that cost",
        "intervals": "95% percentile bootstrap over training runs (disjoint training seeds) and evaluation episodes",
        "per_horizon": per_h,
        "fits": fits,
        "theory": "BC up to H^2; DAgger about H x sup|A*| (lecture, Theorems 2 and 4)",
    }
    files.write_json(out_dir / "horizon.json", result)
    plot(result, out_dir / "horizon.png")
    return result


def _run_dir(h_dir: Path, replicate: int, replicates: int) -> Path:
    """Where training run ``replicate`` of one H lives (the H folder itself for a single run)."""
    return h_dir if replicates == 1 else h_dir / f"train_seeds_{replicate}"


def _replicated_horizon(
    scenario: Scenario, h: int, *, out_dir: Path, labels: int, rounds: int, eval_episodes: int,
    executor: Executor | None, train_seeds: int,
) -> tuple[dict, dict[str, np.ndarray]]:  # fmt: skip
    """:func:`_one_horizon` for each training run; costs ``(K, n)`` per student, the expert's ``(n,)`` once."""
    rows, runs = [], []
    for r in range(train_seeds):
        row, c = _one_horizon(
            with_horizon(replicate_scenario(scenario, r, train_seeds), h), h,
            out_dir=_run_dir(out_dir, r, train_seeds), labels=labels, rounds=rounds,
            eval_episodes=eval_episodes, executor=executor, expert=r == 0,
        )  # fmt: skip
        rows.append(row)
        runs.append(c)
    costs = {"expert": runs[0]["expert"], **{p: np.stack([c[p] for c in runs]) for p in POLICIES}}
    row = dict(rows[0])
    row["J"] = {"expert": float(costs["expert"].mean()), **{p: float(costs[p].mean()) for p in POLICIES}}
    row["gap"] = {p: row["J"][p] - row["J"]["expert"] for p in POLICIES}
    if train_seeds > 1:
        expert_j = float(costs["expert"].mean())
        row["per_training_seed"] = [
            {"labels": r["labels"], "collision_rate": r["collision_rate"],
             "gap": {p: float(c[p].mean()) - expert_j for p in POLICIES}}
            for r, c in zip(rows, runs, strict=True)
        ]  # fmt: skip
    return row, costs


def _one_horizon(
    scenario: Scenario,
    h: int,
    *,
    out_dir: Path,
    labels: int,
    rounds: int,
    eval_episodes: int,
    executor: Executor | None,
    expert: bool = True,
) -> tuple[dict, dict[str, np.ndarray]]:
    """BC and DAgger at one horizon with the same label budget, and their evaluation costs.

    ``expert`` False skips the expert's evaluation (the same policy on the same seeds as another run's).
    """
    demo_episodes, per_round, dagger_demos = horizon_budget(labels, h, rounds)
    demo_seeds = scenario.seeds.train.seeds(demo_episodes)
    chunks = record_episodes(
        scenario, policy_factory("expert"), demo_seeds, out_dir / "demos.mcap", executor=executor
    )
    demos = [c.path for c in chunks]
    data = load_dataset(demos, world_hash=scenario.world_hash())
    train_student(data, scenario=scenario, name=f"bc_H{h}").save(out_dir / "bc")
    dagger_cfg = scenario.dagger.model_copy(
        update={"rounds": rounds, "demo_episodes": dagger_demos, "episodes_per_round": per_round}
    )
    dagger = run_dagger(
        scenario.model_copy(update={"dagger": dagger_cfg}),
        out_dir=out_dir / "dagger",
        demos=demos,
        demo_seeds=demo_seeds[:dagger_demos],
        executor=executor,
    )
    factories = {
        **({"expert": policy_factory("expert")} if expert else {}),
        "bc": student_factory(out_dir / "bc"),
        "dagger": student_factory(out_dir / "dagger" / f"policy_{rounds}"),
    }
    seeds = scenario.seeds.eval.seeds(eval_episodes)
    costs, collisions = {}, {}
    for name, factory in factories.items():
        records = completed(run_episodes(scenario, factory, seeds, executor=executor))
        costs[name] = np.array([episode_cost(r, scenario, horizon_steps=h) for r in records])
        collisions[name] = float(np.mean([r.collided for r in records]))
    row = {
        "H": h,
        "labels": {"bc": len(data), "dagger": dagger.rounds[-1].labels},
        "dagger_rounds": rounds,
        "dagger_episodes_per_round": per_round,
        "J": {k: float(v.mean()) for k, v in costs.items()},
        "gap": {p: float(costs[p].mean() - costs["expert"].mean()) for p in POLICIES} if expert else {},
        "collision_rate": collisions,
    }
    return row, costs


def _two_places(value: float | None) -> str:
    return "n/a (no states)" if value is None else f"{value:.2f}"
