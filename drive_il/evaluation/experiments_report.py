"""Report sections of the theory experiments: ``exp_weights.json``, ``select.json``, ``horizon.json``, ``budget.json``,
``aggrevate_vs_dagger.json`` (:mod:`.aggrevate_report`).

``drive-il dagger --learner exp-weights`` (:mod:`drive_il.learning.exp_weights`), ``drive-il select``
(:mod:`drive_il.learning.selection`) and ``drive-il experiment horizon``
(:mod:`drive_il.experiments.horizon`) each write one JSON file; each present file is read into its
dataclass and rendered from its own fields. Rates print Wilson intervals where the file says n.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from drive_il.evaluation.aggrevate_report import AggreVaTeVsDAgger, aggrevate_section
from drive_il.evaluation.html import Figure, Section, data_uri
from drive_il.evaluation.metrics import wilson_interval
from drive_il.evaluation.paired import Comparison
from drive_il.evaluation.tables import comparison_table, num, ok, rate_ci, text
from drive_il.evaluation.typed_json import parse, read_json
from drive_il.experiments.budget_point import BudgetPoint


@dataclass(frozen=True)
class HedgeRound:
    round: int
    weights: tuple[float, ...]
    drawn: int
    losses: tuple[float, ...]
    own_loss: float
    states: int
    collisions: int


@dataclass(frozen=True)
class Chosen:
    rule: str
    round: int
    index: int
    folder: str
    own_loss: float


@dataclass(frozen=True)
class ExpWeights:
    """``exp_weights.json``: Hedge over a pool of K students for T rounds (losses are 0/1 disagreement)."""

    k: int
    rounds: int
    eta: float
    pool: tuple[str, ...]
    history: tuple[HedgeRound, ...]
    final_weights: tuple[float, ...]
    average_loss: float
    best_fixed_average_loss: float
    average_regret: float
    sqrt_log_k_over_t: float
    chosen: Chosen
    eta_rule: str = ""
    hedge_expected_regret_bound: float = math.nan


@dataclass(frozen=True)
class Candidate:
    folder: str
    tv_gap: float
    plug_in_tv: float
    on_policy_disagreement: float
    eval_cost: float
    eval_collision_rate: float
    val_loss: float | None = None
    eval_cost_std: float = math.nan


@dataclass(frozen=True)
class Select:
    """``select.json``: candidate students ranked by the Scheffé tournament's TV gap to the expert."""

    candidates: tuple[Candidate, ...]
    chosen: str
    truly_best: str
    rank_by_tv: tuple[int, ...]
    rank_by_val_loss: tuple[int, ...]
    rank_by_eval_cost: tuple[int, ...]
    spearman_tv_vs_eval_cost: float
    spearman_val_loss_vs_eval_cost: float
    rollout_episodes: int
    eval_episodes: int
    demo_episodes: int | None = None
    cost: str = ""


@dataclass(frozen=True)
class Advantage:
    states: int
    rollout_steps: int
    sup_abs_advantage: float


@dataclass(frozen=True)
class HorizonRow:
    H: int
    labels: dict[str, int]
    J: dict[str, float]
    gap: dict[str, float]
    collision_rate: dict[str, float]
    advantage: Advantage | None = None


@dataclass(frozen=True)
class Fit:
    gaps: tuple[float, ...]
    gap_ci95: tuple[tuple[float, float], ...]
    exponent: float | None
    exponent_ci95: tuple[float, float] | None
    replicates: int
    replicates_with_a_nonpositive_gap: int
    training_seeds: int = 1
    exponent_per_training_seed: tuple[float | None, ...] = ()


@dataclass(frozen=True)
class Horizon:
    """``horizon.json``: BC's and DAgger's cost gap to the expert against the horizon H."""

    scenario: str
    horizons: tuple[int, ...]
    label_budget: int
    per_horizon: tuple[HorizonRow, ...]
    fits: dict[str, Fit]
    theory: str = ""
    cost: str = ""
    eval_episodes: int | None = None


@dataclass(frozen=True)
class Budget:
    """``budget.json``: each learner at each label budget, over K training runs on the same N episodes."""

    scenario: str
    budgets: tuple[int, ...]
    training_seeds: int
    eval_episodes: int
    points: tuple[BudgetPoint, ...]
    intervals: str = ""
    cost: str = ""
    comparisons: dict[str, tuple[Comparison, ...]] = field(default_factory=dict)
    """Per budget, paired tests on the shared (training run, evaluation seed) pairs (:mod:`~drive_il.experiments.budget_compare`)."""


@dataclass(frozen=True)
class Experiments:
    """The experiment files a folder holds, each read into its dataclass (None where absent), and the
    plots written beside them (``horizon.png``, ``budget.png``) by experiment name."""

    exp_weights: ExpWeights | None = None
    select: Select | None = None
    horizon: Horizon | None = None
    budget: Budget | None = None
    aggrevate_vs_dagger: AggreVaTeVsDAgger | None = None
    pngs: dict[str, bytes] = field(default_factory=dict)

    def present(self) -> list[tuple[str, object]]:
        """``(name, document)`` of every experiment found, in :data:`KINDS` order."""
        return [(name, doc) for name, _, _ in KINDS if (doc := getattr(self, name)) is not None]

    @property
    def any(self) -> bool:
        return bool(self.present())


def exp_weights_section(e: ExpWeights) -> Section:
    bound = e.hedge_expected_regret_bound
    verdict = (f", {'within' if e.average_regret <= bound else 'above'} Hedge's average-regret bound sqrt(ln K / 2T) = {bound:.3f}"
               if ok(bound) else "")  # fmt: skip
    summary = (
        f"Hedge over K={e.k} students for T={e.rounds} rounds (eta = {e.eta:.3f}, {e.eta_rule or 'rule not recorded'}): "
        f"average 0/1 loss of the drawn students {e.average_loss:.3f}, best fixed member {e.best_fixed_average_loss:.3f}, "
        f"average regret {e.average_regret:+.3f} vs sqrt(ln K / T) = {e.sqrt_log_k_over_t:.3f}{verdict} "
        "(one draw of the weights: the bound is on the expectation). "
        f"Chosen by {e.chosen.rule or 'the best iterate'}: {e.chosen.folder} (round {e.chosen.round}, own loss "
        f"{e.chosen.own_loss:.3f}). Final weights: {', '.join(f'{w:.3f}' for w in e.final_weights)}."
    )
    rows = [[str(h.round), str(h.drawn), num(h.weights[h.drawn], 3) if h.drawn < len(h.weights) else "-",
             num(h.own_loss, 3), ", ".join(f"{x:.3f}" for x in h.losses), str(h.states), str(h.collisions)]
            for h in e.history]  # fmt: skip
    header = ("round", "drawn member", "its probability", "its 0/1 loss", "every member's loss on its states",
              "states", "collisions")  # fmt: skip
    pool = [[str(i), f] for i, f in enumerate(e.pool)]
    return Section(
        "Exponential weights (exp_weights.json)",
        (summary,),
        tables=((header, rows), (("member", "folder"), pool)),
    )


def select_section(s: Select) -> Section:
    n = s.eval_episodes
    header = ("candidate", "TV gap", "plug-in TV", "val loss", "disagreement on own states", "eval cost ± std",
              f"collisions [95% Wilson] of {n}", "rank TV / val loss / eval cost")  # fmt: skip
    rows = [[c.folder, num(c.tv_gap, 3), num(c.plug_in_tv, 3), num(c.val_loss, 3), rate_ci(c.on_policy_disagreement, None),
             f"{num(c.eval_cost)} ± {num(c.eval_cost_std)}",
             rate_ci(c.eval_collision_rate, wilson_interval(round(c.eval_collision_rate * n), n)),
             f"{s.rank_by_tv[k]} / {s.rank_by_val_loss[k]} / {s.rank_by_eval_cost[k]}"]
            for k, c in enumerate(s.candidates)]  # fmt: skip
    summary = (
        f"The Scheffé tournament chose {s.chosen}; the best candidate by evaluation cost ({n} evaluation episodes "
        f"each) is {s.truly_best}{' (the same)' if s.chosen == s.truly_best else ''}. Rank correlation with the "
        f"evaluation cost: TV gap {num(s.spearman_tv_vs_eval_cost)}, validation loss "
        f"{num(s.spearman_val_loss_vs_eval_cost)} (Spearman, over {len(s.candidates)} candidates). Each candidate "
        f"rolled out {s.rollout_episodes} validation episodes against {text(s.demo_episodes)} expert demonstrations."
    )
    return Section("Distribution matching selection (select.json)", (summary, s.cost) if s.cost else (summary,),
                   tables=((header, rows),))  # fmt: skip


def _fit(name: str, f: Fit) -> str:
    if f.exponent is None:
        return f"{name.upper()}: no power-law fit (fewer than 2 positive gaps)"
    ci = f" [{f.exponent_ci95[0]:.2f}, {f.exponent_ci95[1]:.2f}]" if f.exponent_ci95 else ""
    over = "episodes" if f.training_seeds == 1 else f"{f.training_seeds} training seeds and episodes"
    each = ("; per training seed: " + ", ".join("-" if k is None else f"{k:.2f}" for k in f.exponent_per_training_seed)
            if f.training_seeds > 1 else "")  # fmt: skip
    return (f"{name.upper()} gap ~ H^{f.exponent:.2f}{ci} (95% bootstrap over {over}; "
            f"{f.replicates_with_a_nonpositive_gap}/{f.replicates} replicates had a gap <= 0{each})")  # fmt: skip


def horizon_section(h: Horizon, png: bytes | None) -> Section:
    n = h.eval_episodes
    policies = sorted({p for r in h.per_horizon for p in r.collision_rate})

    def rate(r: HorizonRow, p: str) -> str:
        v = r.collision_rate.get(p, math.nan)
        return rate_ci(v, wilson_interval(round(v * n), n) if n and ok(v) else None)

    header = ("H", *(f"labels {p}" for p in ("bc", "dagger")), *(f"J {p}" for p in policies),
              *(f"gap {p}" for p in ("bc", "dagger")),
              *(f"collisions {p}" + (f" [95% Wilson] of {n}" if n else " (n not recorded)") for p in policies),
              "sup|A*|")  # fmt: skip
    rows = [[str(r.H), *(text(r.labels.get(p)) for p in ("bc", "dagger")), *(num(r.J.get(p)) for p in policies),
             *(num(r.gap.get(p)) for p in ("bc", "dagger")), *(rate(r, p) for p in policies),
             num(r.advantage.sup_abs_advantage) if r.advantage else "-"]
            for r in h.per_horizon]  # fmt: skip
    summary = (f"{h.scenario}, {h.label_budget} expert labels per learner and horizon: "
               + "; ".join(_fit(name, f) for name, f in sorted(h.fits.items())) + f". Theory: {h.theory or '-'}.")  # fmt: skip
    figures = (Figure(data_uri(png, "png"), "gap against horizon"),) if png else ()
    return Section("Gap against the horizon (horizon.json)", (summary, h.cost) if h.cost else (summary,),
                   tables=((header, rows),), figures=figures)  # fmt: skip


def budget_section(b: Budget, png: bytes | None) -> Section:
    header = (
        "learner",
        "budget",
        "labels (mean)",
        "expert s (mean)",
        "collisions [95%]",
        "cost [95%]",
        "runs x episodes",
    )
    rows = [[p.learner, str(p.budget), num(p.labels, 0), num(p.expert_s, 1),
             rate_ci(p.collision_rate, p.collision_rate_ci95),
             f"{num(p.cost)} [{num(p.cost_ci95[0])}, {num(p.cost_ci95[1])}]",
             f"{p.runs} x {p.episodes // max(p.runs, 1)}"] for p in b.points]  # fmt: skip
    summary = (f"{b.scenario}: every learner at label budgets {list(b.budgets)}, trained on {b.training_seeds} disjoint "
               f"slices of the training seeds, all evaluated on the same {b.eval_episodes} evaluation episodes. "
               f"Intervals: {b.intervals or '-'}.")  # fmt: skip
    figures = (Figure(data_uri(png, "png"), "budget curves"),) if png else ()
    tables = [(header, rows)]
    if b.comparisons:
        head, found = comparison_table([c for tests in b.comparisons.values() for c in tests])
        budgets = [budget for budget, tests in b.comparisons.items() for _ in tests]
        tables.append(
            (("budget", *head), [[budget, *row] for budget, row in zip(budgets, found, strict=True)])
        )
        paired = ("Paired tests at each budget, on the (training run, evaluation seed) pairs both learners drove: exact "
                  "McNemar on collisions, paired bootstrap of the cost; n is the number of pairs.")  # fmt: skip
    else:
        paired = "No paired tests in this budget.json (written before they were added)."
    text_ = (summary, b.cost, paired) if b.cost else (summary, paired)
    return Section("Label budget (budget.json)", text_, tables=tuple(tables), figures=figures)


KINDS: tuple[tuple[str, type, Callable[[Any, bytes | None], Section]], ...] = (
    ("exp_weights", ExpWeights, lambda doc, _png: exp_weights_section(doc)),
    ("select", Select, lambda doc, _png: select_section(doc)),
    ("horizon", Horizon, horizon_section),
    ("budget", Budget, budget_section),
    ("aggrevate_vs_dagger", AggreVaTeVsDAgger, lambda doc, _png: aggrevate_section(doc)),
)
"""Every experiment the report knows, in page order: its name (``<name>.json``, ``<name>.png``, the
:class:`Experiments` field), its dataclass and its section. A new experiment is one line here."""
EXPERIMENT_FILES = tuple(f"{name}.json" for name, _, _ in KINDS)


def load_experiments(folder: Path) -> Experiments:
    """Whichever of :data:`EXPERIMENT_FILES` the folder holds, each read and checked, and their plots."""
    found = {name: parse(cls, read_json(folder / f"{name}.json"), str(folder / f"{name}.json"))
             for name, cls, _ in KINDS if (folder / f"{name}.json").exists()}  # fmt: skip
    pngs = {
        name: (folder / f"{name}.png").read_bytes() for name in found if (folder / f"{name}.png").exists()
    }
    return Experiments(**found, pngs=pngs)


def experiment_sections(e: Experiments) -> list[Section]:
    render = {name: section for name, _, section in KINDS}
    return [render[name](doc, e.pngs.get(name)) for name, doc in e.present()]


def experiments_document(e: Experiments) -> dict:
    """The metrics.json ``experiments`` object: each present experiment's fields, as read."""
    return {name: asdict(doc) for name, doc in e.present()}
