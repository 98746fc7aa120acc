"""Report section of ``aggrevate_vs_dagger.json``: AggreVaTe against DAgger at equal expert compute.

``benchmarks/aggrevate_vs_dagger.py`` trains both from the same demonstrations, spends the same
number of expert decisions on each (DAgger's labels; AggreVaTe's roll-outs on clones, which need
the expert at every roll-out step) and evaluates both, and BC, on the same seeds. The section
says who won with the paired tests, and *why* from the cost-to-go it recorded: AggreVaTe pays
about ``5 x rollout_steps`` expert decisions per priced state, so at equal compute it sees far
fewer states of its own, and when the five actions' costs are near-ties its targets teach little.
"""

from __future__ import annotations

from dataclasses import dataclass

from drive_il.evaluation.html import Section
from drive_il.evaluation.paired import Comparison
from drive_il.evaluation.tables import comparison_table, num, rate_ci

AGGREVATE_FILE = "aggrevate_vs_dagger.json"


@dataclass(frozen=True)
class Spent:
    """What a learner's rounds cost (demonstrations excluded): expert decisions are the shared currency."""

    expert_s: float
    visited_states: int
    rollout_steps: int
    expert_decisions: int
    labels: int
    collection_collisions: int


@dataclass(frozen=True)
class Evaluated:
    """One policy on the evaluation seeds: collisions of n, Wilson 95% interval, mean task cost per episode."""

    collisions: int
    n: int
    rate: float
    wilson95: tuple[float, float]
    mean_cost: float


@dataclass(frozen=True)
class CostToGoDiagnostics:
    """At AggreVaTe's priced states: how often the expert's action was cheapest (fractions in [0, 1]),
    its mean excess over the cheapest and the median spread of the five costs (task-cost units), and
    the probability its soft-argmin target puts on the expert's action."""

    priced_states: int
    expert_action_cheapest: float
    all_five_equal: float
    some_action_collides: float
    expert_action_collides: float
    mean_excess_of_expert_action: float
    median_spread: float
    soft_target_on_expert_action: float
    soft_target_on_expert_action_no_collision: float


@dataclass(frozen=True)
class AggreVaTeSettings:
    rollout_steps: int
    query_every_steps: int
    loss: str
    temperature: float


@dataclass(frozen=True)
class AggreVaTeVsDAgger:
    """``aggrevate_vs_dagger.json``: both learners at equal expert decisions, on one seed range."""

    scenario: str
    seeds: str
    aggrevate: AggreVaTeSettings
    rounds: int
    demo_episodes: int
    expert_compute: dict[str, Spent]
    evaluation: dict[str, Evaluated]
    comparisons: tuple[Comparison, ...]
    cost_to_go: CostToGoDiagnostics


def verdict(doc: AggreVaTeVsDAgger) -> str:
    """Who collides less, AggreVaTe or DAgger, as the paired McNemar test on the shared seeds says it."""
    test = next((c for c in doc.comparisons if {c.a, c.b} == {"aggrevate", "dagger"}
                 and c.metric == "collision_rate"), None)  # fmt: skip
    if test is None:
        return "No paired collision test of AggreVaTe against DAgger in the file."
    first = test.a == "aggrevate"
    agg, dag = (test.value_a, test.value_b) if first else (test.value_b, test.value_a)
    only_agg, only_dag = (test.only_a, test.only_b) if first else (test.only_b, test.only_a)
    if not test.significant:
        outcome = "neither is separable from the other"
    else:
        outcome = "AggreVaTe **loses** to DAgger" if agg > dag else "AggreVaTe beats DAgger"
    return (f"At equal expert compute, {outcome}: collisions {100 * agg:.1f}% against {100 * dag:.1f}%; only "
            f"AggreVaTe crashed on {only_agg} seeds and only DAgger on {only_dag} (exact McNemar, n = {test.n}, "
            f"p {test.p_text}).")  # fmt: skip


def why(doc: AggreVaTeVsDAgger) -> str:
    """The numbers behind the result: states seen at equal compute, and how informative the costs were."""
    a, d = doc.expert_compute.get("aggrevate"), doc.expert_compute.get("dagger")
    c = doc.cost_to_go
    seen = (f"For {num(a.expert_decisions, 0)} expert decisions AggreVaTe visited {a.visited_states} states of its "
            f"own ({a.rollout_steps} roll-out steps on clones); DAgger visited {d.visited_states} for "
            f"{num(d.expert_decisions, 0)}. " if a and d else "")  # fmt: skip
    return seen + (
        f"At its {c.priced_states} priced states the expert's own action was the cheapest in "
        f"{100 * c.expert_action_cheapest:.0f}% and collided in {100 * c.expert_action_collides:.0f}%; it cost on "
        f"average {c.mean_excess_of_expert_action:.4f} more than the cheapest (median spread of the five costs "
        f"{c.median_spread:.4f}, task-cost units); some action collided in {100 * c.some_action_collides:.0f}%. "
        f"The soft-argmin targets (temperature {doc.aggrevate.temperature:g}) put "
        f"{c.soft_target_on_expert_action:.2f} on the expert's action: near-ties teach little beyond avoiding "
        "the actions that collide."
    )


def aggrevate_section(doc: AggreVaTeVsDAgger) -> Section:
    header = ("policy", "expert decisions", "expert s", "states visited", "roll-out steps", "collisions [95%]",
              "mean cost")  # fmt: skip
    rows = []
    for name, e in doc.evaluation.items():
        s = doc.expert_compute.get(name)
        rows.append([name, num(s.expert_decisions, 0) if s else "-", num(s.expert_s, 1) if s else "-",
                     str(s.visited_states) if s else "-", str(s.rollout_steps) if s else "-",
                     f"{e.collisions}/{e.n} {rate_ci(e.rate, e.wilson95)}", num(e.mean_cost, 2)])  # fmt: skip
    settings = doc.aggrevate
    summary = (f"{doc.scenario}, {doc.seeds} seeds: both learners start from the same {doc.demo_episodes} "
               f"demonstrations (BC is round 0) and run {doc.rounds} rounds; AggreVaTe prices one visited "
               f"state in {settings.query_every_steps} with {settings.rollout_steps}-step expert roll-outs "
               f"of each action on clones, scored with the scenario's task cost, loss {settings.loss}. "
               "Expert seconds depend on how busy the cores were; expert decisions do not.")  # fmt: skip
    return Section(
        f"AggreVaTe against DAgger at equal expert compute ({AGGREVATE_FILE})",
        (summary, verdict(doc), why(doc)),
        tables=((header, rows), comparison_table(list(doc.comparisons))),
    )
