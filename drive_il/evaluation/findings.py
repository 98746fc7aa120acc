"""The report's findings: each one a sentence a small function derives from the run's numbers.

A rerun with worse numbers says worse things. Rates carry their Wilson interval; a comparison of
two policies driven on the same seeds is the paired test on those seeds (exact McNemar for
collisions, a paired bootstrap for speed and progress), stated with its n and p and never next
to an unpaired argument that could contradict it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from drive_il.evaluation.bootstrap import safe_ratio
from drive_il.evaluation.metrics import wilson_interval
from drive_il.evaluation.paired import Comparison, compare_collisions, compare_means
from drive_il.evaluation.run_folder import PolicyResult, Run
from drive_il.evaluation.tables import num, ok, pct, rate_ci, takeover_rate, timings
from drive_il.experts.on_sensor import NAME as EXPERT_ON_SENSOR

# The bar a final DAgger student must clear, relative to the expert it imitates.
BAR_COLLISION_FACTOR, BAR_COLLISION_FLOOR, BAR_SPEED_FRACTION = 2.0, 0.03, 0.90
NEAREST_BUDGET_SHARE = 0.02
"""BC's budget counts as DAgger's when within this share of its labels."""


PAIRED_METRICS: tuple[tuple[str, Callable[[PolicyResult], dict[int, float]]], ...] = (
    ("mean_speed_mps", PolicyResult.speed_by_seed),
    ("progress_m", PolicyResult.progress_by_seed),
)
"""Per-episode values compared by a paired bootstrap (a task cost joins here once episodes carry one)."""


def pair_tests(a: PolicyResult, b: PolicyResult) -> list[Comparison]:
    """``a`` against ``b`` on their shared seeds: exact McNemar on collisions, a paired bootstrap
    (``default_rng(0)`` per test, so metrics.json is reproducible) on each :data:`PAIRED_METRICS`."""
    tests = [compare_collisions(a.name, b.name, a.collided_by_seed, b.collided_by_seed)]
    tests += [compare_means(a.name, b.name, metric, values(a), values(b), rng=np.random.default_rng(0))
              for metric, values in PAIRED_METRICS]  # fmt: skip
    return [c for c in tests if c.n > 0]


def comparisons(run: Run) -> list[Comparison]:
    """The paired tests of the final policies: DAgger vs BC, then each of them vs the expert, then the expert's
    planner on the student's information vs the expert, and DAgger vs that planner."""
    expert, on_sensor = run.policies.get("expert"), run.policies.get(EXPERT_ON_SENSOR)
    pairs = [
        (run.dagger, run.bc),
        (run.dagger, expert),
        (run.bc, expert),
        (on_sensor, expert),
        (run.dagger, on_sensor),
    ]
    return [c for a, b in pairs if a is not None and b is not None and a is not b for c in pair_tests(a, b)]


def _find(found: list[Comparison], a: str, b: str, metric: str) -> Comparison | None:
    return next((c for c in found if (c.a, c.b, c.metric) == (a, b, metric)), None)


def _mcnemar_sentence(c: Comparison, label_a: str, label_b: str, *, lead: str = "Paired") -> str:
    if c.only_a == c.only_b == 0:
        verdict = "no seed where only one collided, so no difference to test"
    elif c.significant:
        fewer, more = (label_a, label_b) if c.only_a < c.only_b else (label_b, label_a)
        verdict = f"{fewer} collides less often than {more}, significant at 5%"
    else:
        verdict = f"not significant at 5%: these {c.n} seeds do not show a difference in collisions"
    return (
        f"{lead} on the {c.n} seeds both drove: only {label_a} collided on {c.only_a}, only {label_b} on "
        f"{c.only_b}; exact McNemar p = {c.p_value:.3g}: {verdict}."
    )


def _bootstrap_sentence(c: Comparison, what: str, unit: str, digits: int) -> str:
    lo, hi = c.ci95 or (math.nan, math.nan)
    verdict = "significant at 5%" if c.significant else "not significant at 5%"
    return (
        f"{what} {num(c.value_a, digits)} vs {num(c.value_b, digits)} {unit}: paired difference "
        f"{c.difference:+.{digits}f} {unit} [{lo:+.{digits}f}, {hi:+.{digits}f}], paired bootstrap p "
        f"{c.p_text} on {c.n} seeds ({verdict})."
    )


def _ensemble(p: PolicyResult) -> str:
    """``, K networks`` for an ensemble student (``student.final_ensemble``): a comparison with the
    one-network students beside it is then not of the labels alone."""
    return f", {p.networks} networks" if p.networks is not None and p.networks > 1 else ""


def _dagger_vs_bc(run: Run) -> str | None:
    bcs, rounds = run.bc_by_labels(), [r for r in run.dagger_rounds() if r[1] is not None]
    if not bcs or not rounds:
        return None
    # The final round against BC's nearest budget: a round whose episodes ended in a collision
    # has a few labels fewer than planned, and BC's budgets are the planned counts.
    k, labels, d = rounds[-1]
    n_bc = min(bcs, key=lambda n: (abs(n - labels), n))
    b = bcs[n_bc]
    cd, cb = d.summary.collision_rate, b.summary.collision_rate
    if not ok(cd, cb):
        return None
    head = (f"DAgger round {k} ({labels} labels{_ensemble(d)}) has a collision rate of "
            f"{rate_ci(cd, d.ci95.collision_rate)} vs BC's {rate_ci(cb, b.ci95.collision_rate)} "
            f"at {n_bc} labels{_ensemble(b)}")  # fmt: skip
    if n_bc != labels:
        close = abs(n_bc - labels) <= NEAREST_BUDGET_SHARE * labels
        head += (
            " (BC's nearest budget)"
            if close
            else " (no BC policy was trained at a DAgger budget, so the budgets differ)"
        )
    if cd < cb:
        text = (
            f"{head}: {'no collisions at all' if cd == 0 else f'{cb / cd:.1f}x lower'} at the point estimate."
        )
    else:
        text = f"{head}: DAgger does not beat BC here ({'equal' if cd == cb else 'higher'} collision rate)."
    found = pair_tests(d, b)
    collisions = _find(found, d.name, b.name, "collision_rate")
    if collisions is None:
        return text + (f" The two drove no common seed ({len(d.driven)} and {len(b.driven)} episodes), "
                       "so no paired test is possible.")  # fmt: skip
    text += " " + _mcnemar_sentence(collisions, "DAgger", "BC")
    if (speed := _find(found, d.name, b.name, "mean_speed_mps")) is not None:
        text += " " + _bootstrap_sentence(speed, "Mean speed", "m/s", 2)
    if (progress := _find(found, d.name, b.name, "progress_m")) is not None:
        text += " " + _bootstrap_sentence(progress, "Progress", "m", 0)
    return text


def _bar(run: Run) -> str | None:
    e, d = run.policies.get("expert"), run.dagger
    if e is None or d is None:
        return None
    ec, es = e.summary.collision_rate, e.summary.mean_speed_mps
    dc, ds = d.summary.collision_rate, d.summary.mean_speed_mps
    if not ok(ec, es, dc, ds):
        return None
    max_collision, min_speed = max(BAR_COLLISION_FACTOR * ec, BAR_COLLISION_FLOOR), BAR_SPEED_FRACTION * es
    # As many digits as it takes to show which side of the bar the speed is on.
    digits = next((n for n in (1, 2, 3) if round(ds, n) != round(min_speed, n)), 4)
    misses = [f"collision rate {pct(dc)} > {pct(max_collision)}"] if dc > max_collision else []
    misses += [f"speed {ds:.{digits}f} m/s < {min_speed:.{digits}f} m/s"] if ds < min_speed else []
    verdict = "is met at the point estimate" if not misses else f"is NOT met ({'; '.join(misses)})"
    c_lo, c_hi = d.ci95.collision_rate
    s_lo, s_hi = d.ci95.mean_speed_mps
    on_interval = []
    if ok(c_lo, c_hi):
        on_interval.append(_on_interval(
            "collision rate", dc <= max_collision, Bound("upper", pct(c_hi), c_hi <= max_collision),
            Bound("lower", pct(c_lo), c_lo <= max_collision), pct(max_collision)))  # fmt: skip
    if ok(s_lo, s_hi):
        on_interval.append(_on_interval(
            "speed", ds >= min_speed, Bound("lower", f"{s_lo:.{digits}f} m/s", s_lo >= min_speed),
            Bound("upper", f"{s_hi:.{digits}f} m/s", s_hi >= min_speed), f"{min_speed:.{digits}f} m/s"))  # fmt: skip
    return (
        f"The bar (final DAgger collision rate <= max(2x expert's, 3%) = {pct(max_collision)} and speed >= 90% "
        f"of the expert's = {min_speed:.{digits}f} m/s) {verdict}: {d.name} collides in "
        f"{rate_ci(dc, d.ci95.collision_rate)} of {len(d.driven)} episodes at {ds:.{digits}f} m/s "
        f"({pct(safe_ratio(ds, es), max(0, digits - 1))} of the expert's speed)."
        + (f" On the intervals: {'; '.join(on_interval)}." if on_interval else "")
    )


@dataclass(frozen=True)
class Bound:
    """One end of a 95% interval, as the bar reads it: ``name`` (upper/lower), printed value, whether it meets the bar."""

    name: str
    value: str
    meets: bool


def _on_interval(what: str, point_meets: bool, worse: Bound, better: Bound, bar: str) -> str:
    """How one side of the bar reads on the 95% interval, beside its point estimate.

    A point estimate that meets the bar is shown to meet it only if the ``worse`` end of the interval
    does too; one that misses is a clear miss only if the ``better`` end misses too.
    """
    if point_meets:
        if worse.meets:
            return f"the {what}'s {worse.name} 95% bound {worse.value} clears {bar} too"
        return (f"the {what} is met at the point estimate, but its {worse.name} 95% bound is {worse.value}, on the "
                f"wrong side of {bar}: these episodes do not show the bar is met")  # fmt: skip
    if not better.meets:
        return f"the {what}'s {better.name} 95% bound {better.value} misses {bar} too: a clear miss"
    return (f"the {what}'s {better.name} 95% bound is {better.value}, on the right side of {bar}: these episodes "
            "do not rule out meeting it")  # fmt: skip


def _students_vs_expert(run: Run) -> str | None:
    e, auto = run.policies.get("expert"), run.policies.get("autopilot")
    others = [("BC", run.bc), ("DAgger", run.dagger), ("the simulator's autopilot", auto)]
    others = [(label, p) for label, p in others if p is not None and ok(p.summary.collision_rate)]
    if e is None or not others or not ok(e.summary.mean_speed_mps, e.summary.collision_rate):
        return None
    parts = [
        f"{label}{'' if p is auto else f' ({p.name})'} collides in {rate_ci(p.summary.collision_rate, p.ci95.collision_rate)} "
        f"of {len(p.driven)} episodes at {pct(safe_ratio(p.summary.mean_speed_mps, e.summary.mean_speed_mps), 0)} "
        "of the expert's mean speed"
        for label, p in others
    ]
    return (f"The expert collides in {rate_ci(e.summary.collision_rate, e.ci95.collision_rate)} of {len(e.driven)} "
            f"episodes at {num(e.summary.mean_speed_mps, 1)} m/s; {'; '.join(parts)}.")  # fmt: skip


def _realizability(run: Run) -> str | None:
    known = [r for r in run.rounds if ok(r.agreement_on_expert)]
    if not known:
        return None
    first, last = known[0], known[-1]
    text = (
        "Realizability gap (1 - agreement with the expert on held-out expert states, where there is no "
        f"distribution shift): {pct(1 - first.agreement_on_expert, 0)} for BC on the round-0 demonstrations "
        f"({text_labels(first.labels)}), {pct(1 - last.agreement_on_expert, 0)} in DAgger round {last.round} (it "
        f"agrees with the expert on {pct(last.agreement_on_expert, 0)} of held-out expert states): what the "
        "sensor cannot see of the expert's reasons plus finite data; only the first part survives more labels."
    )
    if bc := [h for h in run.meta.realizability if ok(h.agreement_on_expert)]:
        text += f" BC at {bc[-1].labels} labels: {pct(1 - bc[-1].agreement_on_expert, 0)}."
    if ok(last.agreement_on_own):
        gap = last.agreement_on_expert - last.agreement_on_own
        text += (
            f" Distribution-shift gap (held-out agreement minus agreement on the student's own states) in round "
            f"{last.round}: {pct(last.agreement_on_expert, 0)} vs {pct(last.agreement_on_own, 0)}, "
            + (f"{100 * gap:.1f} points: the part DAgger's own-state labels target." if gap > 0
               else "none: what remains is the realizability gap, not distribution shift.")
        )  # fmt: skip
    return text


def _expert_on_sensor(run: Run) -> str | None:
    """The realizability gap from the expert's side: its planner on the student's information against the
    expert, then the final DAgger student against it, each on the seeds both drove (the planner drives only
    the quick seeds, the expert and the final students the final ones)."""
    e, o, d = run.policies.get("expert"), run.policies.get(EXPERT_ON_SENSOR), run.dagger
    if e is None or o is None:
        return None
    found = pair_tests(o, e)
    vs_expert, speeds = (_find(found, o.name, e.name, m) for m in ("collision_rate", "mean_speed_mps"))
    if vs_expert is None or speeds is None:
        return None
    speed = safe_ratio(speeds.value_a, speeds.value_b)
    text = (
        f"The expert's planner on the student's information ({EXPERT_ON_SENSOR}: only what the student's sensor "
        f"reports, noisy and with missed detections, the other cars' intentions unknown) collides in "
        f"{rate_ci(vs_expert.value_a, vs_expert.ci95_a)} of {vs_expert.n} episodes, the expert in "
        f"{rate_ci(vs_expert.value_b, vs_expert.ci95_b)} of the same, at {pct(speed, 0)} of the expert's speed on "
        "them: what the expert's privilege is worth to the planner itself. "
        + _mcnemar_sentence(vs_expert, "the planner on the student's information", "the expert")
    )
    c = None if d is None else compare_collisions(d.name, o.name, d.collided_by_seed, o.collided_by_seed)
    if c is not None and c.n > 0:
        text += " " + _mcnemar_sentence(
            c,
            "DAgger",
            "the planner on the student's information",
            lead="The final DAgger student against it, paired",
        )
    return text


def text_labels(labels: int | None) -> str:
    return "labels not recorded" if labels is None else f"{labels} labels"


def _takeovers(run: Run) -> str | None:
    driven = [r for r in run.rounds if r.round >= 1 and ok(r.takeovers_per_min)]
    if len(driven) < 2:
        return None
    a, b = driven[0], driven[-1]
    ta, tb = a.takeovers_per_min, b.takeovers_per_min
    trend = "fell" if tb < ta else "rose" if tb > ta else "stayed"
    return (
        f"Expert takeovers {trend} from {takeover_rate(a)}/min in round {a.round} to {takeover_rate(b)}/min in "
        f"round {b.round}{_triggers(b)}, while the expert drove {pct(a.expert_share, 0)} then "
        f"{pct(b.expert_share, 0)} of the steps"
        + (
            " (this folder's rounds.json has no takeover counts, so the rates have no interval)."
            if b.takeovers is None
            else "."
        )
        + _collection_collisions(driven)
    )


def _triggers(r) -> str:
    counts = (r.takeovers_predicted_collision, r.takeovers_low_ttc, r.takeovers_disagreement_in_risk)
    if r.takeovers is None or any(c is None for c in counts):
        return ""
    names = ("a predicted collision", "a low time-to-collision", "disagreement in a risky state")
    said = [f"{c} on {name}" for c, name in zip(counts, names, strict=True) if c]
    return f" ({r.takeovers} takeovers: {', '.join(said)})" if said else f" ({r.takeovers} takeovers)"


def _collection_collisions(driven: list) -> str:
    known = [r for r in driven if r.collisions is not None and r.driven_episodes]
    if not known:
        return ""
    k, n = sum(r.collisions for r in known), sum(r.driven_episodes for r in known)
    return (f" During collection (student driving, expert allowed to take over) {k} of {n} roll-outs "
            f"ended in a collision: {rate_ci(k / n, wilson_interval(k, n))}.")  # fmt: skip


def _decision_time(run: Run) -> str | None:
    found = timings(run)
    if found is None or not ok(found[1].decision_ms_mean, found[2].decision_ms_mean):
        return None
    name, e, s, alone = found
    ratio = safe_ratio(e.decision_ms_mean, s.decision_ms_mean)
    speed = f"{ratio:.1f}x faster" if ratio >= 1 else f"{1 / ratio:.1f}x slower"
    return (
        f"The final student ({name}) decides in {num(s.decision_ms_mean, 3)} ms on average "
        f"(p95 {num(s.decision_ms_p95, 3)} ms) vs the expert's {num(e.decision_ms_mean, 1)} ms "
        f"(p95 {num(e.decision_ms_p95, 1)} ms): {speed}"
        + (" (each measured alone, serially)." if alone else ".")
    )


FINDINGS: tuple[Callable[[Run], str | None], ...] = (
    _dagger_vs_bc, _bar, _students_vs_expert, _realizability, _expert_on_sensor, _takeovers, _decision_time,
)  # fmt: skip


def findings(run: Run) -> list[str]:
    """Every finding whose inputs the run has, in a fixed order."""
    return [text for fn in FINDINGS if (text := fn(run)) is not None]
