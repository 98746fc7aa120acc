"""The report's tables as rows of strings, shared by the HTML page and ``summary.md``.

Rates carry their 95% Wilson interval (collisions, off-road, collisions during collection) or,
for takeovers per driven minute, the exact Poisson interval; per-episode means carry a 95%
percentile bootstrap over episodes. The formatting helpers print '-' for what is not known.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

from drive_il.evaluation.bootstrap import safe_ratio
from drive_il.evaluation.metrics import wilson_interval
from drive_il.evaluation.paired import Comparison, poisson_interval
from drive_il.evaluation.run_folder import PolicyResult, Round, Run, Timing

Table = tuple[tuple[str, ...], list[list[str]]]


def ok(*values: float | None) -> bool:
    """Every value is a finite number."""
    return all(v is not None and math.isfinite(v) for v in values)


def pct(x: float | None, digits: int = 1) -> str:
    return f"{100 * x:.{digits}f}%" if ok(x) else "-"


def num(x: float | None, digits: int = 2) -> str:
    return f"{x:.{digits}f}" if ok(x) else "-"


def text(x) -> str:
    return "-" if x is None else str(x)


def with_ci(value: float, ci: Sequence[float] | None, fmt: Callable[[float | None], str]) -> str:
    """``value [lo, hi]`` in ``fmt``; the bare value when the interval is unknown."""
    if ci is None or not ok(*ci):
        return fmt(value)
    return f"{fmt(value)} [{fmt(ci[0]).rstrip('%')}, {fmt(ci[1])}]"


def rate_ci(rate: float, ci: Sequence[float] | None, digits: int = 1) -> str:
    """A rate with its (Wilson) interval: ``4.5% [2.4, 8.3%]``."""
    return with_ci(rate, ci, lambda x: pct(x, digits))


POLICY_HEADER = (
    "policy", "labels", "networks", "episodes", "collisions [95% Wilson]", "off-road [95% Wilson]", "errors",
    "speed m/s [95% CI]", "progress m [95% CI]", "return [95% CI]", "min TTC s [95% CI]", "jerk m/s³",
    "lane ch./min", "decide ms mean / p95",
)  # fmt: skip


def policy_row(p: PolicyResult) -> list[str]:
    s, ci, driven = p.summary, p.ci95, p.driven
    offroad = sum(e.offroad for e in driven)
    return [
        p.name, text(p.labels), text(p.networks), str(s.episodes), rate_ci(s.collision_rate, ci.collision_rate),
        rate_ci(s.offroad_rate, wilson_interval(offroad, len(driven))), str(s.errors),
        with_ci(s.mean_speed_mps, ci.mean_speed_mps, lambda x: num(x, 1)),
        with_ci(s.progress_m, ci.progress_m, lambda x: num(x, 0)),
        with_ci(s.mean_return, ci.mean_return, lambda x: num(x, 1)),
        with_ci(s.min_ttc_s, ci.min_ttc_s, lambda x: num(x, 2)), num(s.jerk_mps3), num(s.lane_changes_per_min),
        f"{num(s.decision_ms_mean, 3)} / {num(s.decision_ms_p95, 3)}",
    ]  # fmt: skip


def policy_table(run: Run) -> Table:
    return POLICY_HEADER, [policy_row(p) for p in run.policies.values()]


def takeover_rate(r: Round) -> str:
    """Takeovers per driven minute with its Poisson interval when the round logged the count."""
    if r.round == 0:
        return "-"
    ci = poisson_interval(r.takeovers, r.driven_min) if r.takeovers is not None and ok(r.driven_min) else None
    return with_ci(r.takeovers_per_min, ci, num)


def collection_collisions(r: Round) -> str:
    n = r.driven_episodes
    if r.round == 0 or r.collisions is None or not n:
        return "-"
    return f"{r.collisions}/{n}: {rate_ci(r.collisions / n, wilson_interval(r.collisions, n))}"


def triggers(r: Round) -> str:
    counts = (r.takeovers_predicted_collision, r.takeovers_low_ttc, r.takeovers_disagreement_in_risk)
    if r.round == 0 or all(c is None for c in counts):
        return "-"
    return " / ".join(text(c) for c in counts)


ROUNDS_HEADER = (
    "round", "beta", "labels", "visited states", "expert labels", "expert [s]", "roll-outs", "errors", "takeovers", "takeovers/min [95% Poisson]",
    "triggered by: predicted collision / low TTC / disagreement in risk", "expert share",
    "collisions during collection [95% Wilson]", "val loss", "train samples",
)  # fmt: skip


def rounds_table(run: Run) -> Table:
    rows = [
        [str(r.round), num(r.beta), text(r.labels), text(r.visited_states), text(r.expert_labels),
         num(r.expert_s, 1), "expert demonstrations" if r.round == 0 else text(r.episodes),
         str(r.errors), "-" if r.round == 0 else text(r.takeovers), takeover_rate(r), triggers(r),
         pct(r.expert_share), collection_collisions(r), num(r.val_loss, 4), text(r.train_samples)]
        for r in run.rounds
    ]  # fmt: skip
    return ROUNDS_HEADER, rows


AGREEMENT_HEADER = (
    "student", "labels", "held-out expert states: agreement", "realizability gap (1 - held-out agreement)",
    "own states: agreement", "distribution-shift gap (held-out - own)",
)  # fmt: skip


def agreement_table(run: Run) -> Table:
    """Realizability and distribution-shift gaps, per DAgger round and per BC budget."""
    rows = []
    for r in run.rounds:
        own = r.agreement_on_own
        shift = r.agreement_on_expert - own if ok(r.agreement_on_expert, own) else math.nan
        name = "round 0 (BC on the demonstrations)" if r.round == 0 else f"DAgger round {r.round}"
        rows.append([name, text(r.labels), pct(r.agreement_on_expert), pct(1 - r.agreement_on_expert),
                     pct(own), pct(shift)])  # fmt: skip
    for h in run.meta.realizability:
        rows.append(
            [h.policy, str(h.labels), pct(h.agreement_on_expert), pct(1 - h.agreement_on_expert), "-", "-"]
        )
    return AGREEMENT_HEADER, rows


COMPARISON_HEADER = ("a", "b", "metric", "test", "n", "a", "b", "a - b [95% CI]", "only a / only b", "p")


def comparison_table(found: list[Comparison]) -> Table:
    def value(c: Comparison, v: float, ci) -> str:
        return rate_ci(v, ci) if c.metric == "collision_rate" else num(v, 2)

    rows = [
        [c.a, c.b, c.metric, c.test, str(c.n), value(c, c.value_a, c.ci95_a), value(c, c.value_b, c.ci95_b),
         with_ci(c.difference, c.ci95, lambda x: f"{x:+.2f}" if ok(x) else "-")
         if c.metric != "collision_rate" else f"{100 * c.difference:+.1f} points",
         "-" if c.only_a is None else f"{c.only_a} / {c.only_b}", c.p_text.removeprefix("= ")]
        for c in found
    ]  # fmt: skip
    return COMPARISON_HEADER, rows


def timings(run: Run) -> tuple[str, Timing, Timing, bool] | None:
    """(final student's name, expert's and student's decision times, measured alone?).

    ``decision_time.json`` times both alone, serially; the fallback, for folders written before it,
    is the eval summaries, taken while the evaluation workers shared the cores.
    """
    e, s = run.policies.get("expert"), run.dagger or run.bc
    if e is None or s is None:
        return None
    alone = run.decision_time.policies if run.decision_time else {}
    if "expert" in alone and s.name in alone:
        return s.name, alone["expert"], alone[s.name], True
    pooled = [Timing(p.summary.decision_ms_mean, p.summary.decision_ms_p95) for p in (e, s)]
    return s.name, pooled[0], pooled[1], False


def decision_table(run: Run) -> Table | None:
    found = timings(run)
    if found is None:
        return None
    name, e, s, _ = found
    rows = [
        [who, num(t.decision_ms_mean, 3), num(t.decision_ms_p95, 3)] for who, t in (("expert", e), (name, s))
    ]
    ratios = [
        safe_ratio(e.decision_ms_mean, s.decision_ms_mean),
        safe_ratio(e.decision_ms_p95, s.decision_ms_p95),
    ]
    rows.append(["expert / student", *(f"{r:.1f}x" if ok(r) else "-" for r in ratios)])
    return ("policy", "decision ms mean", "decision ms p95"), rows
