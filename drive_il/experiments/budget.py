"""The label-budget experiment: collision rate and cost against expert labels and expert compute, per learner.

The lecture's practical point is that the expert is the expensive part; this experiment prices
every learner in the expert's currency. At each budget B (expert labels) and for each of K
training runs on disjoint slices of the training seeds (:func:`~.horizon.replicate_scenario`):

1. ``bc``: the expert drives ceil(B / H) demonstrations (H decisions an episode); BC trains on them;
2. ``dagger``: DAgger from the first of those demonstrations, ``rounds`` rounds making up about half
   the budget (:func:`~.horizon.horizon_budget`), the expert labelling every visited state;
3. ``hg-dagger``: the same rounds with ``dagger.label: takeover-only`` (HG-DAgger learns from the
   expert's takeovers alone, so it asks for fewer labels than it drives: its points sit left of B, but
   not on the seconds axis, since the expert still watches every state to decide when to take over);
4. ``exp-weights``: Hedge over bootstrap students of the same demonstrations (:mod:`~drive_il.learning.exp_weights`),
   its rounds' labels spent on the losses, not on training;
5. ``query-dagger``: DAgger with ``dagger.query: budget`` (:mod:`~drive_il.learning.queries`): the same
   demonstrations and per-round label budget as ``dagger``, spent on the most uncertain states of
   :data:`QUERY_SPREAD` times as many roll-outs (the student drives them all: beta 0);

then every student drives the same N evaluation seeds. Each point is one (learner, budget) with
its labels and expert seconds averaged over the K runs, the collision rate and the cost of
:mod:`drive_il.learning.cost` over all K x N episodes, and 95% intervals from a two-level bootstrap
(runs with replacement, then each run's episodes with replacement). ``budget.json`` has every run
and, per budget, the paired tests of :mod:`.budget_compare` (McNemar on collisions, paired bootstrap
of the cost; DAgger vs BC and every other learner vs DAgger).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from drive_il.config import BetaSchedule, LabelMode, QueryMode, Scenario
from drive_il.errors import ConfigError, Problem
from drive_il.evaluation.records import completed
from drive_il.experiments.budget_compare import budget_comparisons
from drive_il.experiments.budget_point import BudgetPoint
from drive_il.experiments.horizon import horizon_budget, replicate_scenario
from drive_il.experiments.horizon_fit import two_level_bootstrap
from drive_il.jobs import files
from drive_il.jobs.folder import JobFolder
from drive_il.learning.bc import train_student
from drive_il.learning.cost import episode_cost
from drive_il.learning.dagger import decision_seconds, run_dagger
from drive_il.learning.exp_weights import run_exp_weights
from drive_il.learning.students import student_factory
from drive_il.policies.registry import policy_factory
from drive_il.recording.dataset import load_dataset
from drive_il.rollout.collection import record_episodes
from drive_il.rollout.executors import Executor
from drive_il.rollout.heartbeat import Heartbeat
from drive_il.rollout.runner import run_episodes

LEARNERS = ("bc", "dagger", "hg-dagger", "exp-weights", "query-dagger")
QUERY_SPREAD = 3
"""``query-dagger`` drives this many times ``dagger``'s roll-outs a round and labels as many states: a third."""


@dataclass(frozen=True)
class BudgetRun:
    """One learner's student at one budget from one training run, and how it drove the evaluation seeds.

    Attributes:
        labels: expert labels the learner asked for (trained on, or for exp-weights scored with).
        expert_s: the expert's decision time those labels cost [s].
        collided: ``(N,)`` per evaluation seed, in seed order.
        cost: ``(N,)`` per-episode cost (:func:`~drive_il.learning.cost.episode_cost`).
        seeds: ``(N,)`` the evaluation seed of each entry (the pairs of :mod:`.budget_compare`);
            empty in runs written before it was kept.
    """

    learner: str
    budget: int
    train_seed: int
    labels: int
    expert_s: float
    folder: str
    collided: tuple[bool, ...]
    cost: tuple[float, ...]
    seeds: tuple[int, ...] = ()


def check_options(scenario: Scenario, *, budgets: Sequence[int], train_seeds: int, eval_episodes: int,
                  rounds: int) -> None:  # fmt: skip
    """Refuse, before anything runs, options the experiment cannot run with: one line each."""
    if not budgets or any(b < 1 for b in budgets):
        raise ConfigError([Problem("--budgets", "", f"expected positive label counts, got {list(budgets)}")])
    for name, value, least in (("--train-seeds", train_seeds, 1), ("--eval-episodes", eval_episodes, 1),
                               ("--rounds", rounds, 1)):  # fmt: skip
        if value < least:
            raise ConfigError([Problem(name, "", f"must be at least {least}, got {value}")])
    h = scenario.timing.decisions_per_episode
    for b in budgets:
        horizon_budget(b, h, rounds)  # refuses a budget too small for the demonstrations and rounds


def run_budget(
    scenario: Scenario,
    *,
    budgets: Sequence[int],
    out_dir: Path,
    train_seeds: int = 3,
    eval_episodes: int = 200,
    rounds: int = 2,
    learners: Sequence[str] = LEARNERS,
    executor: Executor | None = None,
    seed: int = 0,
    on_event: Callable[[str], None] = lambda message: None,
    job: JobFolder | None = None,
) -> dict:
    """The experiment (module docstring); writes and returns ``budget.json`` and ``budget.png``."""
    check_options(
        scenario, budgets=budgets, train_seeds=train_seeds, eval_episodes=eval_episodes, rounds=rounds
    )
    unknown = sorted(set(learners) - set(LEARNERS))
    if unknown:
        raise ConfigError(
            [Problem("--learners", "", f"unknown {unknown}; choose from {', '.join(LEARNERS)}")]
        )
    eval_seeds = scenario.seeds.eval.seeds(eval_episodes)
    runs: list[BudgetRun] = []
    for r in range(train_seeds):
        replicate = replicate_scenario(scenario, r, train_seeds)
        for b in sorted(budgets):
            step = f"B{b}_train_seed_{r}"
            if job is not None and (done := job.done(step)) is not None:
                found = [BudgetRun(**{**d, "collided": tuple(d["collided"]), "cost": tuple(d["cost"]),
                                      "seeds": tuple(d.get("seeds", ()))}) for d in done["runs"]]  # fmt: skip
            else:
                folder = out_dir / f"train_seed_{r}" / f"B{b}"
                found = _one_budget(replicate, b, r, folder, learners, eval_seeds, rounds, executor,
                                    on_event=on_event)  # fmt: skip
                if job is not None:
                    job.complete(step, outputs=[folder], data={"runs": [asdict(x) for x in found]})
            runs += found
            on_event(f"B={b}, training seed {r}: " + ", ".join(
                f"{x.learner} {np.mean(x.collided):.1%} collisions ({x.labels} labels, {x.expert_s:.0f} s)"
                for x in found))  # fmt: skip
    points = aggregate(runs, rng=np.random.default_rng(seed))
    comparisons = budget_comparisons(runs, rng=np.random.default_rng(seed))
    result = {
        "scenario": scenario.name,
        "budgets": sorted(budgets),
        "training_seeds": train_seeds,
        "eval_episodes": eval_episodes,
        "eval_seeds": [eval_seeds[0], eval_seeds[-1]],
        "rounds": rounds,
        "cost": "sum over the episode of the task cost (the scenario's cost: section, each step in [0, 1)), a collision costing 1 per decision left (learning/cost.py)",
        "intervals": "95% percentile bootstrap over training runs, then each run's evaluation episodes",
        "points": [asdict(p) for p in points],
        "comparisons": {b: [asdict(c) for c in tests] for b, tests in comparisons.items()},
        "runs": [asdict(x) for x in runs],
    }
    files.write_json(out_dir / "budget.json", result)
    plot(
        points,
        out_dir / "budget.png",
        title=f"{scenario.name}: {train_seeds} training seeds x {eval_episodes} episodes",
    )
    return result


def _one_budget(scenario: Scenario, budget: int, replicate: int, out_dir: Path, learners: Sequence[str],
                eval_seeds: list[int], rounds: int, executor: Executor | None, *,
                on_event: Callable[[str], None]) -> list[BudgetRun]:  # fmt: skip
    """Every learner at one budget on one training run, each evaluated on ``eval_seeds``; progress lines
    (each phase, and every 30 s within one) go to ``on_event``, so a long cell is never silent."""
    cell = f"B={budget}, training seed {replicate}"
    h = scenario.timing.decisions_per_episode
    demo_episodes, per_round, dagger_demos = horizon_budget(budget, h, rounds)
    demo_seeds = scenario.seeds.train.seeds(demo_episodes)
    on_event(f"{cell}: the expert drives {len(demo_seeds)} demonstrations")
    chunks = record_episodes(
        scenario, policy_factory("expert"), demo_seeds, out_dir / "demos.mcap", executor=executor,
        on_episode=Heartbeat(on_event, f"{cell} demonstrations", len(demo_seeds)),
    )  # fmt: skip
    demos = [c.path for c in chunks]
    records = sorted((rec for c in chunks for rec in c.records), key=lambda rec: rec.seed)
    first = {rec.seed for rec in records[:dagger_demos]}
    demo_s = decision_seconds(records)
    first_s = decision_seconds([rec for rec in records if rec.seed in first])
    data = load_dataset(demos, world_hash=scenario.world_hash())
    trained: dict[str, tuple[Path, int, float]] = {}
    if "bc" in learners:
        train_student(data, scenario=scenario, name=f"bc_B{budget}").save(out_dir / "bc")
        trained["bc"] = (out_dir / "bc", len(data), demo_s)
    dagger_cfg = scenario.dagger.model_copy(
        update={"rounds": rounds, "demo_episodes": dagger_demos, "episodes_per_round": per_round}
    )
    query = {"query": QueryMode.BUDGET, "query_budget": per_round * h, "beta": BetaSchedule.ZERO,
             "episodes_per_round": per_round * QUERY_SPREAD}  # fmt: skip
    variants = (("dagger", {"label": LabelMode.ALL}), ("hg-dagger", {"label": LabelMode.TAKEOVER_ONLY}),
                ("query-dagger", query))  # fmt: skip
    for name, update in variants:
        if name not in learners:
            continue
        cfg = dagger_cfg.model_copy(update=update)
        on_event(f"{cell}: {name}")
        result = run_dagger(scenario.model_copy(update={"dagger": cfg}), out_dir=out_dir / name, demos=demos,
                            demo_seeds=sorted(first), executor=executor, on_event=on_event)  # fmt: skip
        spent = first_s + sum(s.expert_s for s in result.rounds[1:])
        trained[name] = (out_dir / name / f"policy_{rounds}", result.rounds[-1].labels, spent)
    if "exp-weights" in learners:
        hedge = scenario.model_copy(update={"dagger": dagger_cfg})
        on_event(f"{cell}: exp-weights")
        summary = run_exp_weights(hedge, out_dir=out_dir / "exp-weights", demos=demos, executor=executor,
                                  on_event=on_event)  # fmt: skip
        queried = sum(h["states"] for h in summary["history"])
        spent = demo_s + sum(h["expert_s"] for h in summary["history"])
        trained["exp-weights"] = (out_dir / "exp-weights" / "policy_chosen", len(data) + queried, spent)
    out = []
    for name, (folder, labels, expert_s) in trained.items():
        heartbeat = Heartbeat(on_event, f"{cell} evaluating {name}", len(eval_seeds))
        driven = completed(run_episodes(scenario, student_factory(folder), eval_seeds, executor=executor,
                                        on_episode=heartbeat))  # fmt: skip
        by_seed = {rec.seed: rec for rec in driven}
        kept = [by_seed[s] for s in eval_seeds if s in by_seed]
        out.append(BudgetRun(
            learner=name, budget=budget, train_seed=replicate, labels=int(labels), expert_s=float(expert_s),
            folder=str(folder), collided=tuple(bool(rec.collided) for rec in kept),
            cost=tuple(episode_cost(rec, scenario, horizon_steps=h) for rec in kept),
            seeds=tuple(rec.seed for rec in kept),
        ))  # fmt: skip
    return out


def aggregate(runs: Sequence[BudgetRun], *, rng: np.random.Generator) -> list[BudgetPoint]:
    """One :class:`BudgetPoint` per (learner, budget), in learner then budget order."""
    points = []
    for learner in LEARNERS:
        for budget in sorted({x.budget for x in runs if x.learner == learner}):
            group = [x for x in runs if x.learner == learner and x.budget == budget]
            collided = [np.asarray(x.collided, float) for x in group]
            costs = [np.asarray(x.cost, float) for x in group]
            rate, rate_ci = two_level_bootstrap(collided, rng=rng)
            cost, cost_ci = two_level_bootstrap(costs, rng=rng)
            points.append(BudgetPoint(
                learner=learner, budget=budget, runs=len(group), episodes=sum(len(c) for c in collided),
                labels=float(np.mean([x.labels for x in group])), expert_s=float(np.mean([x.expert_s for x in group])),
                collision_rate=rate, collision_rate_ci95=rate_ci, cost=cost, cost_ci95=cost_ci,
            ))  # fmt: skip
    return points


def plot(points: Sequence[BudgetPoint], path: Path, *, title: str) -> Path:
    """Collision rate and cost against labels and against expert seconds, one line per learner, 95% bands."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharex="col")
    for learner in LEARNERS:
        mine = [p for p in points if p.learner == learner]
        if not mine:
            continue
        for col, x_of in enumerate((lambda p: p.labels, lambda p: p.expert_s)):
            x = [x_of(p) for p in mine]
            for row, (y_of, ci_of) in enumerate(((lambda p: 100 * p.collision_rate, lambda p: 100 * np.asarray(p.collision_rate_ci95)),
                                                  (lambda p: p.cost, lambda p: np.asarray(p.cost_ci95)))):  # fmt: skip
                ax = axes[row][col]
                low, high = np.asarray([ci_of(p) for p in mine]).T
                ax.fill_between(x, low, high, alpha=0.15)
                ax.plot(x, [y_of(p) for p in mine], "o-", label=f"{learner} (n={mine[0].episodes} per point)")
    for col, name in enumerate(("expert labels", "expert compute [s]")):
        axes[1][col].set_xlabel(name)
        axes[0][col].set_xscale("log")
        axes[1][col].set_xscale("log")
    axes[0][0].set_ylabel("collisions [%]")
    axes[1][0].set_ylabel("cost per episode")
    axes[0][0].legend(fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
