"""The report's figures, as base64 PNG data URIs (no Software metadata, so no URL lands in the page).

One plot holds one n per curve: the budget figure re-measures every policy on the evaluation seeds
all of them drove (the final policies' larger evaluations are in the table), and every point says
its n. Rates carry Wilson intervals, per-minute counts Poisson ones, means bootstrap ones. Round 0
is the expert's demonstrations: it has no takeovers and no collection to plot.
"""

from __future__ import annotations

import io
from dataclasses import dataclass

import numpy as np

from drive_il.evaluation.bootstrap import bootstrap_ci
from drive_il.evaluation.html import data_uri
from drive_il.evaluation.metrics import wilson_interval
from drive_il.evaluation.paired import poisson_interval
from drive_il.evaluation.run_folder import PolicyResult, Round, Run
from drive_il.evaluation.tables import ok, text


def png(fig) -> str:
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, metadata={"Software": None})
    return data_uri(buf.getvalue(), "png")


@dataclass(frozen=True)
class OnSeeds:
    """A policy measured on a given set of seeds: n, collision rate (Wilson) and mean speed (bootstrap)."""

    n: int
    collision_rate: float
    collision_ci: tuple[float, float]
    speed_mps: float
    speed_ci: tuple[float, float]


def on_seeds(p: PolicyResult, seeds: list[int]) -> OnSeeds:
    chosen = set(seeds)
    episodes = [e for e in p.driven if e.seed in chosen]
    k, n = sum(e.collided for e in episodes), len(episodes)
    speeds = np.array([e.mean_speed_mps for e in episodes])
    speed = float(np.nanmean(speeds)) if np.isfinite(speeds).any() else float("nan")
    return OnSeeds(n, k / n if n else float("nan"), wilson_interval(k, n), speed,
                   bootstrap_ci(speeds, rng=np.random.default_rng(0)))  # fmt: skip


def _errorbar(ax, xs, values, cis, *, label: str, marker: str = "o", scale: float = 1.0, **kw) -> None:
    """Points with asymmetric error bars; points or bounds that are not finite are left out."""
    rows = [
        (x, scale * v, scale * lo, scale * hi)
        for x, v, (lo, hi) in zip(xs, values, cis, strict=True)
        if ok(v)
    ]
    if not rows:
        return
    x, v, lo, hi = (np.array(c, np.float64) for c in zip(*rows, strict=True))
    err = np.vstack([np.nan_to_num(v - lo, nan=0.0).clip(0), np.nan_to_num(hi - v, nan=0.0).clip(0)])
    ax.errorbar(x, v, yerr=err, marker=marker, capsize=3, label=label, **kw)


def budget_figure(run: Run) -> str | None:
    """Collision rate and speed against expert labels, BC vs DAgger, on the seeds every policy drove."""
    from matplotlib.figure import Figure

    series = {
        "BC": [(n, p) for n, p in sorted(run.bc_by_labels().items())],
        "DAgger": [(lab, p) for _, lab, p in run.dagger_rounds() if lab is not None],
    }
    seeds = run.shared_seeds()
    if not any(series.values()) or not seeds:
        return None
    n = len(seeds)
    measured = {label: [(x, on_seeds(p, seeds)) for x, p in pts] for label, pts in series.items()}
    fig = Figure(figsize=(10, 3.8), layout="constrained")
    panels = (
        ("collision", 100.0, "collision rate [%] (95% Wilson)"),
        ("speed", 1.0, "mean speed [m/s] (95% bootstrap)"),
    )
    for ax, (what, scale, ylabel) in zip(fig.subplots(1, 2), panels, strict=True):
        for (label, pts), marker in zip(measured.items(), "os", strict=True):
            values = [getattr(m, f"{what}_rate" if what == "collision" else "speed_mps") for _, m in pts]
            cis = [m.collision_ci if what == "collision" else m.speed_ci for _, m in pts]
            _errorbar(
                ax,
                [x for x, _ in pts],
                values,
                cis,
                label=f"{label} (n={n} per point)",
                marker=marker,
                scale=scale,
            )
        for name, style in (("expert", "--"), ("autopilot", ":")):
            if name in run.policies:
                m = on_seeds(run.policies[name], seeds)
                value = m.collision_rate if what == "collision" else m.speed_mps
                if ok(value):
                    ax.axhline(scale * value, ls=style, color="grey", label=f"{name} (n={m.n})")
        ax.set(xlabel="expert labels", ylabel=ylabel)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(f"Against the label budget: every policy on the same {n} evaluation seeds\n"
                 "(the final policies' larger evaluations are in the table)", fontsize=10)  # fmt: skip
    return png(fig)


def _takeover_panel(ax, rounds: list[Round]) -> None:
    ks = [r.round for r in rounds]
    cis = [poisson_interval(r.takeovers, r.driven_min) if r.takeovers is not None and ok(r.driven_min)
           else (float("nan"),) * 2 for r in rounds]  # fmt: skip
    _errorbar(ax, ks, [r.takeovers_per_min for r in rounds], cis, label="all triggers (95% Poisson)")
    for attr, label, marker in (("takeovers_predicted_collision", "predicted collision", "^"),
                                ("takeovers_low_ttc", "low TTC", "v"),
                                ("takeovers_disagreement_in_risk", "disagreement in risk", "d")):  # fmt: skip
        counts = [getattr(r, attr) for r in rounds]
        if any(c for c in counts) and all(
            c is not None and ok(r.driven_min) for c, r in zip(counts, rounds, strict=True)
        ):
            ax.plot(
                ks,
                [c / r.driven_min for c, r in zip(counts, rounds, strict=True)],
                marker + "--",
                label=label,
            )
    for r in rounds:  # n: the driven minutes where logged, else the roll-outs
        n = (
            f"{r.driven_min:.0f} min"
            if ok(r.driven_min) and r.driven_min
            else f"{text(r.episodes)} roll-outs"
        )
        if ok(r.takeovers_per_min):
            ax.annotate(
                n, (r.round, r.takeovers_per_min), fontsize=7, textcoords="offset points", xytext=(4, 4)
            )
    ax.set(title="expert takeovers", ylabel="per driven minute")


def _collision_panel(ax, rounds: list[Round]) -> None:
    known = [r for r in rounds if r.collisions is not None and r.driven_episodes]
    rates = [r.collisions / r.driven_episodes for r in known]
    cis = [wilson_interval(r.collisions, r.driven_episodes) for r in known]
    _errorbar(
        ax,
        [r.round for r in known],
        rates,
        cis,
        label="collisions (95% Wilson)",
        scale=100.0,
        color="tab:red",
    )
    for r, v in zip(known, rates, strict=True):
        ax.annotate(f"{r.collisions}/{r.driven_episodes}", (r.round, 100 * v), fontsize=7,
                    textcoords="offset points", xytext=(4, 4))  # fmt: skip
    ax.set(title="collisions during collection", ylabel="% of roll-outs")


def _series(ax, xs, ys, ns, style: str, label: str) -> None:
    """A line of points in % (``ys`` shares), each annotated with its n (states or steps) when known."""
    ax.plot(xs, [100 * y for y in ys], style, label=label)
    for x, y, n in zip(xs, ys, ns, strict=True):
        if n and ok(y):
            ax.annotate(f"n={n}", (x, 100 * y), fontsize=6, textcoords="offset points", xytext=(3, 3))


def _agreement_panel(ax, run: Run) -> None:
    """Held-out agreement (the realizability gap's complement) of every round and BC budget, own-state agreement."""
    rounds = [r for r in run.rounds if r.labels is not None]
    own = [r for r in rounds if ok(r.agreement_on_own)]
    bc = [h for h in run.meta.realizability if ok(h.agreement_on_expert)]
    _series(ax, [r.labels for r in rounds], [r.agreement_on_expert for r in rounds],
            [r.holdout_states for r in rounds], "o-", "DAgger rounds: held-out expert states")  # fmt: skip
    _series(ax, [r.labels for r in own], [r.agreement_on_own for r in own], [r.own_states_judged for r in own], "s-",
            "DAgger rounds: own states")  # fmt: skip
    if bc:
        _series(ax, [h.labels for h in bc], [h.agreement_on_expert for h in bc], [h.holdout_states for h in bc],
                "^:", "BC: held-out expert states")  # fmt: skip
    ax.set(title="agreement with the expert (n: states, where logged)", ylabel="%", xlabel="expert labels")


def rounds_figure(run: Run) -> str | None:
    """Per DAgger round (1..K): takeovers by trigger, collisions during collection, who drove, agreements."""
    from matplotlib.figure import Figure

    driven = [r for r in run.rounds if r.round >= 1]
    if not run.rounds:
        return None
    fig = Figure(figsize=(16, 3.6), layout="constrained")
    axes = fig.subplots(1, 4)
    _takeover_panel(axes[0], driven)
    _collision_panel(axes[1], driven)
    ks = [r.round for r in driven]
    _series(
        axes[2],
        ks,
        [r.expert_share for r in driven],
        [r.steps for r in driven],
        "o-",
        "expert share of steps",
    )
    axes[2].plot(ks, [100 * r.beta for r in driven], "--", label="beta")
    axes[2].set(title="who drove", ylabel="%")
    _agreement_panel(axes[3], run)
    for ax in axes[:3]:
        ax.set(xlabel="DAgger round", xticks=ks)
    for ax in axes:
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    return png(fig)


def curves_figure(run: Run) -> str | None:
    """Per-epoch training and validation loss of every round's student (``policy_K/curves.json``)."""
    from matplotlib.figure import Figure

    with_curves = [r for r in run.rounds if r.curves is not None]
    if not with_curves:
        return None
    fig = Figure(figsize=(7, 3.8), layout="constrained")
    ax = fig.subplots()
    colors = [f"C{i % 10}" for i in range(len(with_curves))]
    for r, color in zip(with_curves, colors, strict=True):
        for loss, style, split in (
            (r.curves.train_loss, "-", "train"),
            (r.curves.val_loss, "--", "validation"),
        ):
            ax.plot(np.arange(1, len(loss) + 1), loss, style, color=color, label=f"round {r.round} {split}")
    ax.set(
        title="training curves (solid: train, dashed: validation)",
        xlabel="epoch",
        ylabel="loss (training objective, per label)",
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=6, ncol=2)
    return png(fig)
