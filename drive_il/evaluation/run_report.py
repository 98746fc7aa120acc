"""Report of one finished ``drive-il run`` folder: ``report.html``, ``metrics.json`` and ``summary.md``.

The folder holds per-policy evaluations (``eval/<policy>.json``), the DAgger
round log (``rounds.json``), the expert's and the final student's decision time
measured alone (``decision_time.json``, see :mod:`.decision_time`) and optional
GIFs. Everything printed is computed from those numbers; in particular every
"finding" is a sentence a small function derives from them, so a rerun with
worse numbers says worse things.
The HTML is self-contained (figures and GIFs are base64 data URIs, inline CSS)
so it can be mailed or archived without its folder.
"""

from __future__ import annotations

import base64
import html
import io
import json
import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from drive_il.errors import DriveILError
from drive_il.evaluation.bootstrap import (
    EPISODE_METRICS,
    episode_ci95,
    intervals_overlap,
    nan_to_none,
    safe_ratio,
)
from drive_il.evaluation.metrics import paired_collisions
from drive_il.jobs import files

_BC = re.compile(r"bc_(\d+)")
_DAGGER = re.compile(r"dagger_round_(\d+)")
# The bar a final DAgger student must clear, relative to the expert it imitates.
BAR_COLLISION_FACTOR, BAR_COLLISION_FLOOR, BAR_SPEED_FRACTION = 2.0, 0.03, 0.90


class RunFolderError(DriveILError):
    """A run folder lacks a file the report needs, or one of its files is malformed."""


@dataclass(frozen=True)
class ReportPaths:
    html: Path
    metrics_json: Path
    summary_md: Path


@dataclass(frozen=True)
class PolicyResult:
    """One policy's evaluation: its ``Summary`` JSON plus bootstrap intervals over its episodes."""

    name: str
    labels: int | None
    summary: dict
    ci95: dict[str, tuple[float, float]]
    episodes: int
    collided_by_seed: dict[int, bool] = field(default_factory=dict)
    """Per evaluation seed, whether the episode ended in a collision (for paired comparisons)."""

    def num(self, key: str) -> float:
        """A summary value as a float; null (e.g. simulator-decided timing) becomes NaN."""
        value = self.summary.get(key)
        return math.nan if value is None else float(value)


@dataclass(frozen=True)
class Run:
    meta: dict
    policies: dict[str, PolicyResult]  # report order: expert, autopilot, bc_N by N, dagger rounds by K
    rounds: list[dict]
    gifs: dict[str, bytes]  # "<policy>_best" / "<policy>_worst" -> GIF bytes
    decision_time: dict | None = None  # decision_time.json; None in folders written before it

    def bc_by_labels(self) -> dict[int, PolicyResult]:
        return {int(m[1]): p for n, p in self.policies.items() if (m := _BC.fullmatch(n))}

    def dagger_rounds(self) -> list[tuple[int, int | None, PolicyResult]]:
        """(round, cumulative labels, policy), by round."""
        return sorted(
            (int(m[1]), p.labels, p) for n, p in self.policies.items() if (m := _DAGGER.fullmatch(n))
        )

    @property
    def bc(self) -> PolicyResult | None:
        bcs = self.bc_by_labels()
        return bcs[max(bcs)] if bcs else None

    @property
    def dagger(self) -> PolicyResult | None:
        return self.dagger_rounds()[-1][2] if self.dagger_rounds() else None


def _read_json(path: Path):
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise RunFolderError(f"{path}: missing (is this a finished `drive-il run` folder?)") from None
    except (OSError, ValueError) as exc:
        raise RunFolderError(f"{path}: cannot read: {exc}") from None


def _order(name: str) -> tuple:
    for rank, pattern in ((2, _BC), (3, _DAGGER)):
        if m := pattern.fullmatch(name):
            return (rank, int(m[1]), name)
    return ({"expert": 0, "autopilot": 1}.get(name, 4), 0, name)


def _listed(run_dir: Path, meta: dict) -> tuple[list[Path], list[Path]]:
    """The evaluation files and animations the run's manifest (``run.json``) lists, in report order.

    Nothing else in the folder is read: a leftover ``eval/dagger_round_7.json`` of an earlier job
    must not become this run's final result. Folders written before the manifest listed its files
    fall back to every ``eval/*.json`` and ``eval/*.gif``.
    """
    if "evaluations" not in meta:
        return (
            sorted((run_dir / "eval").glob("*.json"), key=lambda f: _order(f.stem)),
            sorted((run_dir / "eval").glob("*.gif"), key=lambda f: f.stem),
        )
    listed = meta.get("evaluations"), meta.get("animations", [])
    if not all(isinstance(v, list) and all(isinstance(p, str) for p in v) for v in listed):
        raise RunFolderError(f"{run_dir / 'run.json'}: evaluations, animations: expected lists of file names")
    for name in (*listed[0], *listed[1]):
        if Path(name).is_absolute() or ".." in Path(name).parts:
            raise RunFolderError(
                f"{run_dir / 'run.json'}: {name}: listed files must lie inside the run folder"
            )
    evaluations = sorted((run_dir / p for p in listed[0]), key=lambda f: _order(f.stem))
    return evaluations, sorted((run_dir / p for p in listed[1]), key=lambda f: f.stem)


def load_run(run_dir: Path) -> Run:
    """Read a run folder; bootstrap intervals use ``default_rng(0)`` per policy, so they are reproducible."""
    run_dir = Path(run_dir)
    meta = _read_json(run_dir / "run.json")
    evaluations, animations = _listed(run_dir, meta)
    if not evaluations:
        raise RunFolderError(f"{run_dir / 'eval'}: no policy evaluations (eval/<policy>.json)")
    rounds_file = run_dir / "rounds.json"
    rounds = _read_json(rounds_file) if rounds_file.exists() else []
    if not isinstance(rounds, list) or not all(isinstance(r, dict) and "round" in r for r in rounds):
        raise RunFolderError(f"{rounds_file}: expected a list of round objects, each with a 'round'")
    rounds = sorted(rounds, key=lambda r: r["round"])
    round_labels = {f"dagger_round_{r['round']}": r.get("labels") for r in rounds}
    policies = {}
    for file in evaluations:
        doc = _read_json(file)
        if not isinstance(doc, dict) or not isinstance(doc.get("summary"), dict):
            raise RunFolderError(f"{file}: not a policy evaluation (no 'summary' object)")
        episodes = doc.get("episodes") or []
        name = doc.get("policy") or file.stem
        labels = doc.get("labels")
        if labels is None:  # a student's budget is implied by its name (BC) or its round (DAgger)
            labels = int(m[1]) if (m := _BC.fullmatch(name)) else round_labels.get(name)
        driven = driven_rows(episodes)
        ci = episode_ci95(driven, rng=np.random.default_rng(0))
        collided = {int(e["seed"]): bool(e["collided"]) for e in driven if "seed" in e and "collided" in e}
        policies[name] = PolicyResult(name, labels, doc["summary"], ci, len(episodes), collided)
    try:
        gifs = {f.stem: f.read_bytes() for f in animations}
    except OSError as exc:
        raise RunFolderError(
            f"{exc.filename}: listed in run.json but cannot be read: {exc.strerror}"
        ) from None
    timing_file = run_dir / "decision_time.json"
    timing = _read_json(timing_file) if timing_file.exists() else None
    if timing is not None and not (isinstance(timing, dict) and isinstance(timing.get("policies"), dict)):
        raise RunFolderError(f"{timing_file}: expected an object with a 'policies' object")
    return Run(meta, policies, rounds, gifs, timing)


def driven_rows(episodes: list) -> list:
    """The episode rows that were driven to an end: error episodes are in no interval and no pairing."""
    return [e for e in episodes if isinstance(e, dict) and not e.get("error")]


def error_count(p: PolicyResult) -> str:
    """The errors column: the summary's count, or (older folders) its error rate times its episodes."""
    if p.summary.get("errors") is not None:
        return str(p.summary["errors"])
    rate, episodes = p.num("error_rate"), p.summary.get("episodes", p.episodes)
    return str(round(rate * episodes)) if _ok(rate) else "-"


def _ok(*values: float | None) -> bool:
    return all(v is not None and math.isfinite(v) for v in values)


def _pct(x: float | None, digits: int = 1) -> str:
    return f"{100 * x:.{digits}f}%" if _ok(x) else "-"


def _num(x: float | None, digits: int = 2) -> str:
    return f"{x:.{digits}f}" if _ok(x) else "-"


def _with_ci(value: float, ci: Sequence[float], fmt: Callable[[float | None], str]) -> str:
    if not _ok(*ci):
        return fmt(value)
    return f"{fmt(value)} [{fmt(ci[0]).rstrip('%')}, {fmt(ci[1])}]"


def _str(x) -> str:
    return "-" if x is None else str(x)


TABLE_HEADER = (
    "policy", "labels", "episodes", "collisions [95% CI]", "off-road", "errors", "speed m/s [95% CI]",
    "progress m [95% CI]", "return [95% CI]", "min TTC s [95% CI]", "jerk m/s³", "lane ch./min",
    "decide ms mean / p95",
)  # fmt: skip


def policy_rows(run: Run) -> list[list[str]]:
    """One row of strings per policy; shared by the HTML and the markdown tables."""

    def ci(p: PolicyResult, key: str, digits: int | None) -> str:
        return _with_ci(p.num(key), p.ci95[key], _pct if digits is None else lambda x: _num(x, digits))

    return [
        [p.name, _str(p.labels), str(p.summary.get("episodes", p.episodes)), ci(p, "collision_rate", None),
         _pct(p.num("offroad_rate")), error_count(p), ci(p, "mean_speed_mps", 1), ci(p, "progress_m", 0),
         ci(p, "mean_return", 1), ci(p, "min_ttc_s", 2), _num(p.num("jerk_mps3")), _num(p.num("lane_changes_per_min")),
         f"{_num(p.num('decision_ms_mean'), 3)} / {_num(p.num('decision_ms_p95'), 3)}"]
        for p in run.policies.values()
    ]  # fmt: skip


NEAREST_BUDGET_SHARE = 0.02
"""BC's budget counts as DAgger's when within this share of its labels."""


def _dagger_vs_bc(run: Run) -> str | None:
    bcs, rounds = run.bc_by_labels(), [r for r in run.dagger_rounds() if r[1] is not None]
    if not bcs or not rounds:
        return None
    # The final round against BC's nearest budget: a round whose episodes ended in a collision
    # has a few labels fewer than planned, and BC's budgets are the planned counts.
    k, labels, d = rounds[-1]
    n_bc = min(bcs, key=lambda n: (abs(n - labels), n))
    close = abs(n_bc - labels) <= NEAREST_BUDGET_SHARE * labels
    b = bcs[n_bc]
    cd, cb = d.num("collision_rate"), b.num("collision_rate")
    if not _ok(cd, cb):
        return None
    head = f"DAgger round {k} ({labels} labels) has a collision rate of {_pct(cd)} vs BC's {_pct(cb)} at {n_bc} labels"
    if n_bc != labels:
        head += (
            " (BC's nearest budget)"
            if close
            else " (no BC policy was trained at a DAgger budget, so the budgets differ)"
        )
    if cd < cb:
        text = f"{head}: {'no collisions at all' if cd == 0 else f'{cb / cd:.1f}x lower'}."
    else:
        text = f"{head}: DAgger does not beat BC here ({'equal' if cd == cb else 'higher'} collision rate)."
    text += f" Mean speed {_num(d.num('mean_speed_mps'), 1)} vs {_num(b.num('mean_speed_mps'), 1)} m/s."
    if intervals_overlap(d.ci95["collision_rate"], b.ci95["collision_rate"]) and cd != cb:
        text += f" The 95% intervals overlap, so with {d.episodes} and {b.episodes} episodes the collision difference is not conclusive."
    paired = paired_collisions(d.collided_by_seed, b.collided_by_seed)
    if paired.n:
        verdict = "significant at 5%" if paired.p_value < 0.05 else "not significant at 5%"
        text += (
            f" Paired on the {paired.n} seeds both drove: only DAgger collided on {paired.only_a}, only BC on"
            f" {paired.only_b}; exact McNemar p = {paired.p_value:.3g} ({verdict})."
        )
    return text


def _students_vs_expert(run: Run) -> str | None:
    e, auto = run.policies.get("expert"), run.policies.get("autopilot")
    others = [("BC", run.bc), ("DAgger", run.dagger), ("the simulator's autopilot", auto)]
    others = [(label, p) for label, p in others if p is not None and _ok(p.num("collision_rate"))]
    if e is None or not others or not _ok(e.num("mean_speed_mps"), e.num("collision_rate")):
        return None
    parts = [
        f"{label}{'' if p is auto else f' ({p.name})'} collides in {_pct(p.num('collision_rate'))} of episodes at "
        f"{_pct(safe_ratio(p.num('mean_speed_mps'), e.num('mean_speed_mps')), 0)} of the expert's mean speed"
        for label, p in others
    ]
    return f"The expert collides in {_pct(e.num('collision_rate'))} of episodes at {_num(e.num('mean_speed_mps'), 1)} m/s; {'; '.join(parts)}."


def _realizability(run: Run) -> str | None:
    known = [r for r in run.rounds if _ok(r.get("agreement_on_expert"))]
    if not known:
        return None
    r = known[-1]
    ceiling, own = float(r["agreement_on_expert"]), r.get("agreement_on_own")
    text = (
        f"In round {r['round']} the student agrees with the expert on {_pct(ceiling, 0)} of held-out expert states "
        f"(the realizability gap: {_pct(1 - ceiling, 0)} disagreement, from what the sensor cannot see of the "
        f"expert's reasons and from finite data; only the first part survives more labels)."
    )
    if _ok(own):
        gap = ceiling - float(own)
        text += f" On the states it visits itself it agrees on {_pct(own, 0)}" + (
            f", {100 * gap:.1f} points lower (the distribution-shift gap DAgger targets)."
            if gap > 0
            else ", at the ceiling: what remains is the sensor's limit, not distribution shift."
        )
    return text


def _takeovers(run: Run) -> str | None:
    driven = [r for r in run.rounds if r["round"] >= 1 and _ok(r.get("takeovers_per_min"))]
    if len(driven) < 2:
        return None
    a, b = driven[0], driven[-1]
    ta, tb = float(a["takeovers_per_min"]), float(b["takeovers_per_min"])
    trend = "fell" if tb < ta else "rose" if tb > ta else "stayed"
    return (
        f"Expert takeovers {trend} from {ta:.2f}/min in round {a['round']} to {tb:.2f}/min in round {b['round']}, "
        f"while the expert drove {_pct(a.get('expert_share'), 0)} then {_pct(b.get('expert_share'), 0)} of the steps."
    )


def _timings(run: Run) -> tuple[str, dict[str, float], dict[str, float], bool] | None:
    """(final student's name, expert's and student's decision_ms_mean/_p95, measured alone?).

    ``decision_time.json`` times both alone, serially; the fallback, for folders written before it,
    is the eval summaries, taken while the evaluation workers shared the cores.
    """
    e, s = run.policies.get("expert"), run.dagger or run.bc
    if e is None or s is None:
        return None
    keys = ("decision_ms_mean", "decision_ms_p95")
    alone = (run.decision_time or {}).get("policies", {})
    if isinstance(alone.get("expert"), dict) and isinstance(alone.get(s.name), dict):
        e_ms, s_ms = ({k: math.nan if d.get(k) is None else float(d[k]) for k in keys}
                      for d in (alone["expert"], alone[s.name]))  # fmt: skip
        return s.name, e_ms, s_ms, True
    return s.name, {k: e.num(k) for k in keys}, {k: s.num(k) for k in keys}, False


def _decision_time(run: Run) -> str | None:
    timings = _timings(run)
    if timings is None or not _ok(timings[1]["decision_ms_mean"], timings[2]["decision_ms_mean"]):
        return None
    name, e, s, alone = timings
    ratio = safe_ratio(e["decision_ms_mean"], s["decision_ms_mean"])
    speed = f"{ratio:.1f}x faster" if ratio >= 1 else f"{1 / ratio:.1f}x slower"
    return (
        f"The final student ({name}) decides in {_num(s['decision_ms_mean'], 3)} ms on average "
        f"(p95 {_num(s['decision_ms_p95'], 3)} ms) vs the expert's {_num(e['decision_ms_mean'], 1)} ms "
        f"(p95 {_num(e['decision_ms_p95'], 1)} ms): {speed}"
        + (" (each measured alone, serially)." if alone else ".")
    )


def _bar(run: Run) -> str | None:
    e, d = run.policies.get("expert"), run.dagger
    if e is None or d is None:
        return None
    ec, es, dc, ds = (p.num(k) for p in (e, d) for k in ("collision_rate", "mean_speed_mps"))
    if not _ok(ec, es, dc, ds):
        return None
    max_collision, min_speed = max(BAR_COLLISION_FACTOR * ec, BAR_COLLISION_FLOOR), BAR_SPEED_FRACTION * es
    # As many digits as it takes to show which side of the bar the speed is on.
    digits = next((n for n in (1, 2, 3) if round(ds, n) != round(min_speed, n)), 4)
    share = safe_ratio(ds, es)
    misses = [f"collision rate {_pct(dc)} > {_pct(max_collision)}"] if dc > max_collision else []
    misses += [f"speed {ds:.{digits}f} m/s < {min_speed:.{digits}f} m/s"] if ds < min_speed else []
    verdict = "is met" if not misses else f"is NOT met ({'; '.join(misses)})"
    return (
        f"The bar (final DAgger collision rate <= max(2x expert's, 3%) = {_pct(max_collision)} and speed >= 90% "
        f"of the expert's = {min_speed:.{digits}f} m/s) {verdict}: {d.name} collides in {_pct(dc)} at "
        f"{ds:.{digits}f} m/s ({_pct(share, max(0, digits - 1))} of the expert's speed)."
    )


FINDINGS: tuple[Callable[[Run], str | None], ...] = (
    _dagger_vs_bc, _bar, _students_vs_expert, _realizability, _takeovers, _decision_time,
)  # fmt: skip


def findings(run: Run) -> list[str]:
    """Every finding whose inputs the run has, in a fixed order."""
    return [text for fn in FINDINGS if (text := fn(run)) is not None]


def _png(fig) -> str:
    """Figure as a base64 data URI; no Software metadata, so no URL ends up in the report."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, metadata={"Software": None})
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def budget_figure(run: Run) -> str | None:
    """Collision rate and speed against expert labels, BC vs DAgger, expert/autopilot as reference lines."""
    from matplotlib.figure import Figure

    series = {
        "BC": [(n, p) for n, p in sorted(run.bc_by_labels().items())],
        "DAgger": [(lab, p) for _, lab, p in run.dagger_rounds() if lab is not None],
    }
    if not any(series.values()):
        return None
    fig = Figure(figsize=(10, 3.8), layout="constrained")
    for ax, (metric, scale, ylabel) in zip(
        fig.subplots(1, 2),
        (("collision_rate", 100.0, "collision rate [%]"), ("mean_speed_mps", 1.0, "mean speed [m/s]")),
        strict=True,
    ):
        for (label, pts), marker in zip(series.items(), "os", strict=True):
            points = [(x, scale * p.num(metric), [scale * c for c in p.ci95[metric]]) for x, p in pts]
            points = [(x, v, np.nan_to_num(ci, nan=v)) for x, v, ci in points if _ok(v)]
            if points:
                xs, vs = [x for x, _, _ in points], [v for _, v, _ in points]
                err = np.array([[max(0.0, v - lo), max(0.0, hi - v)] for _, v, (lo, hi) in points]).T
                ax.errorbar(xs, vs, yerr=err, marker=marker, capsize=3, label=label)
        for name, style in (("expert", "--"), ("autopilot", ":")):
            if name in run.policies and _ok(run.policies[name].num(metric)):
                ax.axhline(scale * run.policies[name].num(metric), ls=style, color="grey", label=name)
        ax.set(xlabel="expert labels", ylabel=ylabel)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("Performance against label budget at equal budgets (95% bootstrap intervals)")
    return _png(fig)


def rounds_figure(run: Run) -> str | None:
    """Per DAgger round: takeovers/min, expert share (with beta) and the two agreements."""
    from matplotlib.figure import Figure

    if not run.rounds:
        return None
    k = [r["round"] for r in run.rounds]

    def col(key: str, scale: float = 1.0) -> list[float]:
        return [math.nan if r.get(key) is None else scale * float(r[key]) for r in run.rounds]

    panels = {  # (title, y label) -> lines of (rounds.json key, scale, legend, style)
        ("expert takeovers", "per minute"): [("takeovers_per_min", 1, "takeovers/min", "o-")],
        ("who drove", "%"): [
            ("expert_share", 100, "expert share of steps", "o-"),
            ("beta", 100, "beta", "--"),
        ],
        ("agreement with the expert", "%"): [
            ("agreement_on_expert", 100, "on expert's states (ceiling)", "o-"),
            ("agreement_on_own", 100, "on student's own states", "s-"),
        ],
    }
    fig = Figure(figsize=(12, 3.5), layout="constrained")
    for ax, ((title, ylabel), lines) in zip(fig.subplots(1, 3), panels.items(), strict=True):
        for key, scale, label, style in lines:
            ax.plot(k, col(key, scale), style, label=label)
        ax.set(title=title, ylabel=ylabel, xlabel="DAgger round", xticks=k)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    return _png(fig)


_CSS = """body{font-family:system-ui,sans-serif;margin:2em;max-width:1400px;color:#222}
table{border-collapse:collapse;font-size:13px;margin:.5em 0}th,td{border:1px solid #ccc;padding:3px 7px;text-align:right}
th{background:#f0f0f0}td:first-child,th:first-child{text-align:left}img{max-width:100%}
figure{display:inline-block;margin:.5em}code{background:#f4f4f4;padding:1px 4px}li{margin:.3em 0}"""


def _html_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def _md_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    def line(cells: Sequence[str]) -> str:
        return "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"

    return "\n".join([line(header), line(["---"] * len(header)), *(line(r) for r in rows)])


_ROUND_COLUMNS = {  # rounds.json key -> (column, format)
    "round": ("round", _str), "beta": ("beta", _num), "labels": ("labels", _str), "episodes": ("episodes", _str),
    "errors": ("errors", _str), "takeovers_per_min": ("takeovers/min", _num), "expert_share": ("expert share", _pct),
    "val_loss": ("val loss", lambda x: _num(x, 4)), "train_samples": ("train samples", _str),
}  # fmt: skip
_AGREEMENT_COLUMNS = {
    "round": ("round", _str), "agreement_on_expert": ("agreement on expert's states (ceiling)", _pct),
    "agreement_on_own": ("agreement on own states", _pct), "gap": ("gap (ceiling - own)", _pct),
}  # fmt: skip


def _rounds_table(rounds: list[dict], columns: dict[str, tuple[str, Callable]]) -> str:
    def gap(r: dict) -> float | None:
        ceiling, own = r.get("agreement_on_expert"), r.get("agreement_on_own")
        return ceiling - own if _ok(ceiling, own) else None

    rows = [
        [fmt(gap(r) if key == "gap" else r.get(key)) for key, (_, fmt) in columns.items()] for r in rounds
    ]
    return _html_table([title for title, _ in columns.values()], rows)


def _decision_table(run: Run) -> str | None:
    timings = _timings(run)
    if timings is None:
        return None
    name, e, s, _ = timings
    keys = ("decision_ms_mean", "decision_ms_p95")
    rows = [[who, *(_num(t[k], 3) for k in keys)] for who, t in (("expert", e), (name, s))]
    ratios = [safe_ratio(e[k], s[k]) for k in keys]
    rows.append(["expert / student", *(f"{r:.1f}x" if _ok(r) else "-" for r in ratios)])
    return _html_table(("policy", "decision ms mean", "decision ms p95"), rows)


def _html(run: Run, found: list[str]) -> str:
    m, esc = run.meta, html.escape
    parts = [
        f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>drive-il run: {esc(str(m.get('scenario')))}</title>"
        f"<style>{_CSS}</style></head><body><h1>drive-il run: {esc(str(m.get('scenario')))}</h1>",
        f"<p>scenario hash <code>{esc(str(m.get('scenario_hash')))}</code>, action space {esc(str(m.get('action_space')))}, "
        f"sensor {esc(str(m.get('sensor')))}, {len(m.get('eval_seeds') or [])} evaluation seeds, "
        f"label budgets {esc(str(m.get('label_budgets')))}, wall time {_num(m.get('wall_time_s'), 0)} s<br>"
        f"<code>{esc(str(m.get('command')))}</code></p>",
        "<h2>Findings</h2><ul>" + "".join(f"<li>{esc(t)}</li>" for t in found) + "</ul>",
        "<h2>Policies</h2><p>Intervals are 95% percentile bootstraps over episodes (min TTC: of the median).</p>",
        _html_table(TABLE_HEADER, policy_rows(run)),
        "<h2>Performance against label budget</h2>",
    ]
    fig = budget_figure(run)
    parts.append(
        f"<img alt='performance against label budget' src='{fig}'>" if fig else "<p>No students.</p>"
    )
    parts.append("<h2>DAgger rounds</h2>")
    if run.rounds:
        parts += [
            f"<img alt='DAgger rounds' src='{rounds_figure(run)}'>",
            _rounds_table(run.rounds, _ROUND_COLUMNS),
        ]
        parts += ["<h2>Realizability gap</h2><p>Agreement on the expert's own states is the ceiling the "
                  "student's sensor allows; agreement on its own states below it is distribution shift.</p>",
                  _rounds_table(run.rounds, _AGREEMENT_COLUMNS)]  # fmt: skip
    else:
        parts.append("<p>No DAgger rounds in this run.</p>")
    parts += ["<h2>Decision time</h2>", _decision_table(run) or "<p>No expert or student to compare.</p>"]
    if run.decision_time:
        parts.append(
            "<p>One timed decision per step, from the sensor array to the action (a student's features and "
            "safety veto included, the simulator excluded), each policy driving alone on evaluation seeds "
            f"{esc(str(run.decision_time.get('seeds')))}; the policy table's decide ms come from the pooled "
            "evaluations, where the workers share the cores.</p>"
        )
    if run.gifs:
        parts.append("<h2>Episodes</h2>")
        parts += [
            f"<figure><img alt='{esc(stem)}' src='data:image/gif;base64,{base64.b64encode(data).decode('ascii')}'>"
            f"<figcaption>{esc(stem.replace('_best', ' (best)').replace('_worst', ' (worst)'))}</figcaption></figure>"
            for stem, data in run.gifs.items()
        ]
    return "\n".join(parts) + "\n</body></html>\n"


def metrics_document(run: Run) -> dict:
    """The metrics.json content: every policy under its own name plus ``bc``/``dagger`` aliases."""

    def entry(p: PolicyResult) -> dict:
        return {**p.summary, "labels": p.labels, "ci95": {k: list(p.ci95[k]) for k in EPISODE_METRICS}}

    policies = {name: entry(p) for name, p in run.policies.items()}
    for alias, p in (("bc", run.bc), ("dagger", run.dagger)):
        if p is not None:
            policies[alias] = entry(p)
    doc = {"scenario": run.meta.get("scenario"), "policies": policies}
    if run.decision_time is not None:
        doc["decision_time"] = run.decision_time
    return nan_to_none(doc)


def write_report(run_dir: Path) -> ReportPaths:
    """Write ``report.html``, ``metrics.json`` and ``summary.md`` into ``run_dir`` and return their paths."""
    run_dir = Path(run_dir)
    run = load_run(run_dir)
    found = findings(run)
    paths = ReportPaths(run_dir / "report.html", run_dir / "metrics.json", run_dir / "summary.md")
    files.write_json(paths.metrics_json, metrics_document(run), indent=2, allow_nan=False)
    files.write_text(paths.html, _html(run, found))
    md = [f"# drive-il run: {run.meta.get('scenario')}", "", _md_table(TABLE_HEADER, policy_rows(run)), ""]
    md += ["## Findings", "", *(f"- {t}" for t in found), ""]
    files.write_text(paths.summary_md, "\n".join(md))
    return paths
