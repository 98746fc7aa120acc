"""CLI for the theory pieces: ``dagger --learner exp-weights|aggrevate``, ``select``, ``experiment horizon``.

Kept apart from :mod:`drive_il.cli.main`, which only registers these; each command prints its
numbers and writes them as JSON beside its logs.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from drive_il.cli.options import (
    add_executor_options,
    add_output_options,
    claim_output,
    executor_of,
    out_folder,
)
from drive_il.errors import ConfigError, Problem
from drive_il.jobs import files

LEARNERS = ("ftl", "exp-weights", "aggrevate")


def add_dagger_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--learner",
        choices=LEARNERS,
        default="ftl",
        help="ftl: follow-the-leader DAgger (default); exp-weights: Hedge over a finite pool; "
        "aggrevate: cost-to-go labels by roll-outs on simulator clones",
    )
    parser.add_argument(
        "--pool", nargs="+", metavar="DIR", default=(), help="exp-weights: the K student folders"
    )


def check_learner(args: argparse.Namespace) -> None:
    """Refuse learner options that do not go together, before any worker starts."""
    if args.pool and args.learner != "exp-weights":
        raise ConfigError([Problem("--pool", "", "only --learner exp-weights takes a pool")])


def run_learner(args: argparse.Namespace, scenario, executor, job) -> int:
    """``drive-il dagger`` with a learner other than FTL, its roll-outs on ``executor``."""
    demos = [Path(p) for p in args.demos]
    out = Path(args.out)
    if args.learner == "exp-weights":
        from drive_il.learning.exp_weights import run_exp_weights

        summary = run_exp_weights(
            scenario, out_dir=out, demos=demos, pool=args.pool, executor=executor, on_event=print
        )
        chosen = summary["chosen"]
        print(
            f"K={summary['k']} T={summary['rounds']} eta={summary['eta']:.3f}: average 0/1 loss "
            f"{summary['average_loss']:.3f} (best fixed member {summary['best_fixed_average_loss']:.3f}, "
            f"average regret {summary['average_regret']:+.3f}) vs sqrt(ln K / T) = {summary['sqrt_log_k_over_t']:.3f}"
        )
        print(f"chosen: {chosen['folder']} (round {chosen['round']}, own loss {chosen['own_loss']:.3f})")
        print(f"final weights: {', '.join(f'{w:.3f}' for w in summary['final_weights'])}")
        print(f"wrote {out}: exp_weights.json, policy_chosen/, round_K_part*.mcap")
        return 0
    from drive_il.learning.aggrevate import aggrevate_learner
    from drive_il.learning.dagger import run_dagger

    result = run_dagger(
        scenario,
        out_dir=out,
        demos=demos,
        executor=executor,
        on_event=print,
        learner=aggrevate_learner(scenario),
        job=job,
    )
    steps = sum(r.rollout_steps for r in result.rounds)
    print(f"roll-out price: {steps} simulator steps on clones, {result.rounds[-1].labels} labels")
    print(f"wrote {out}: policy_K/, round_K_part*.mcap (with /drive_il/cost_to_go), rounds.json")
    return 0


def _cmd_select(args: argparse.Namespace) -> int:
    from drive_il.learning.selection import select
    from drive_il.scenarios import load_scenario

    out = out_folder(args.out)
    scenario = load_scenario(args.scenario)
    for name, value in (("--episodes", args.episodes), ("--eval-episodes", args.eval_episodes)):
        if value < 1:
            raise ConfigError([Problem(name, "", f"must be at least 1, got {value}")])
    for folder in args.candidates:
        if not Path(folder).is_dir():
            raise ConfigError([Problem(folder, "", "not a student folder")])
    with executor_of(args) as executor:
        result = select(
            scenario,
            candidates=[Path(c) for c in args.candidates],
            demos=[Path(d) for d in args.demos],
            out_dir=out,
            episodes=args.episodes,
            eval_episodes=args.eval_episodes,
            executor=executor,
            on_event=print,
        )
    print(f"{'candidate':<40} {'TV gap':>7} {'plug-in TV':>10} {'val loss':>8} {'disagree':>8} "
          f"{'J eval':>7} {'collide':>7}  rank TV/val/J")  # fmt: skip
    for k, c in enumerate(result["candidates"]):
        val = "-" if c["val_loss"] is None else f"{c['val_loss']:.3f}"
        print(
            f"{_short(c['folder']):<40} {c['tv_gap']:7.3f} {c['plug_in_tv']:10.3f} {val:>8} "
            f"{c['on_policy_disagreement']:8.1%} {c['eval_cost']:7.2f} {c['eval_collision_rate']:7.0%}  "
            f"{result['rank_by_tv'][k]}/{result['rank_by_val_loss'][k]}/{result['rank_by_eval_cost'][k]}"
        )
    print(f"Scheffé choice: {result['chosen']}; truly best by eval cost: {result['truly_best']}")
    print(
        f"rank correlation with eval cost: TV {_f(result['spearman_tv_vs_eval_cost'])}, "
        f"validation loss {_f(result['spearman_val_loss_vs_eval_cost'])}"
    )
    out.mkdir(parents=True, exist_ok=True)
    files.write_json(out / "select.json", result)
    print(f"wrote {out / 'select.json'}")
    return 0


def _short(folder: str) -> str:
    """The candidate's last two path parts: enough to tell round folders of different runs apart."""
    path = Path(folder)
    return f"{path.parent.name}/{path.name}"[-40:]


def _f(x: float) -> str:
    return "n/a" if x is None or not math.isfinite(x) else f"{x:+.2f}"


def _integers(option: str, text: str) -> list[int]:
    try:
        return [int(x) for x in text.split(",")]
    except ValueError:
        raise ConfigError([Problem(option, "", f"expected integers like 10,20,40, got {text!r}")]) from None


def _cmd_budget(args: argparse.Namespace) -> int:
    from drive_il.experiments.budget import run_budget
    from drive_il.scenarios import load_scenario

    out = out_folder(args.out)
    scenario = load_scenario(args.scenario)
    budgets = _integers("--budgets", args.budgets)
    learners = [x.strip() for x in args.learners.split(",") if x.strip()]
    settings = f"{scenario.content_hash()} B={budgets} K={args.train_seeds} N={args.eval_episodes} "
    settings += f"rounds={args.rounds} learners={learners}"
    with (
        claim_output(args, kind="experiment-budget", scenario_hash=settings) as job,
        executor_of(args) as executor,
    ):
        result = run_budget(
            scenario, budgets=budgets, out_dir=out, train_seeds=args.train_seeds, eval_episodes=args.eval_episodes,
            rounds=args.rounds, learners=learners, executor=executor, seed=args.seed, on_event=print, job=job,
        )  # fmt: skip
    for p in result["points"]:
        lo, hi = p["collision_rate_ci95"]
        print(f"{p['learner']:<11} B={p['budget']:<6} labels {p['labels']:8.0f}  expert {p['expert_s']:7.1f} s  "
              f"collisions {p['collision_rate']:6.1%} [{lo:.1%}, {hi:.1%}]  cost {p['cost']:.2f}  "
              f"({p['runs']} runs x {p['episodes'] // max(p['runs'], 1)} episodes)")  # fmt: skip
    print(f"wrote {args.out}/budget.json, {args.out}/budget.png")
    return 0


def _cmd_horizon(args: argparse.Namespace) -> int:
    from drive_il.experiments.horizon import run_horizon
    from drive_il.scenarios import load_scenario

    out = out_folder(args.out)
    scenario = load_scenario(args.scenario)
    horizons = _integers("--horizons", args.horizons)
    settings = f"{scenario.content_hash()} H={horizons} labels={args.labels} rounds={args.rounds} "
    settings += (
        f"eval={args.eval_episodes} advantage={args.advantage_episodes} train_seeds={args.train_seeds}"
    )
    with (
        claim_output(args, kind="experiment-horizon", scenario_hash=settings) as job,
        executor_of(args) as executor,
    ):
        result = run_horizon(
            scenario,
            horizons=horizons,
            out_dir=out,
            labels=args.labels,
            rounds=args.rounds,
            eval_episodes=args.eval_episodes,
            advantage_episodes=args.advantage_episodes,
            advantage_rollout_steps=args.advantage_rollout_steps,
            train_seeds=args.train_seeds,
            executor=executor,
            seed=args.seed,
            on_event=print,
            job=job,
        )
    for name in ("bc", "dagger"):
        fit = result["fits"][name]
        ci = fit["exponent_ci95"]
        exponent = "n/a (fewer than 2 positive gaps)" if fit["exponent"] is None else f"{fit['exponent']:.2f}"
        interval = f" [{ci[0]:.2f}, {ci[1]:.2f}]" if ci else ""
        print(
            f"{name.upper()}: gap ~ H^{exponent}{interval} (95% bootstrap over {fit['training_seeds']} training "
            "seed(s) and episodes; "
            f"{fit['replicates_with_a_nonpositive_gap']}/{fit['replicates']} replicates had a gap <= 0)"
        )
    sup = ", ".join(
        "n/a" if (a := r["advantage"]["sup_abs_advantage"]) is None else f"{a:.2f}"
        for r in result["per_horizon"]
    )
    print(
        f"sup|A*| estimate per H ({result['per_horizon'][0]['advantage']['rollout_steps']}-step roll-outs): {sup}"
    )
    print(f"wrote {args.out}/horizon.json, {args.out}/horizon.png")
    return 0


def add_commands(commands) -> None:
    """Register ``select`` and ``experiment`` on the top-level subparsers."""
    sel = commands.add_parser(
        "select", help="distribution matching: pick the candidate student closest to the expert in TV"
    )
    sel.add_argument("candidates", nargs="+", metavar="CANDIDATE", help="student folders")
    sel.add_argument("--demos", nargs="+", required=True, metavar="LOG", help="expert demonstrations")
    sel.add_argument("--scenario", required=True, metavar="SCENARIO")
    sel.add_argument("--episodes", type=int, default=10, help="roll-outs per candidate (default 10)")
    sel.add_argument("--eval-episodes", type=int, default=20, help="true evaluation episodes (default 20)")
    add_executor_options(sel, workers=2)
    sel.add_argument("--out", default="logs/select", metavar="DIR", help="roll-out logs and select.json")
    sel.set_defaults(run=_cmd_select)

    experiment = commands.add_parser("experiment", help="experiments that show a piece of the theory")
    kinds = experiment.add_subparsers(dest="experiment", required=True, metavar="EXPERIMENT")
    horizon = kinds.add_parser("horizon", help="BC and DAgger gaps against the episode horizon")
    horizon.add_argument("scenario", metavar="SCENARIO")
    horizon.add_argument(
        "--horizons", default="10,20,40,80", help="decisions per episode (default 10,20,40,80)"
    )
    horizon.add_argument(
        "--labels", type=int, default=400, help="expert labels per learner and H (default 400)"
    )
    horizon.add_argument("--rounds", type=int, default=2, help="DAgger rounds (default 2)")
    horizon.add_argument("--eval-episodes", type=int, default=20, help="per policy and H (default 20)")
    horizon.add_argument("--advantage-episodes", type=int, default=2, help="BC episodes probed for sup|A*|")
    horizon.add_argument(
        "--advantage-rollout-steps",
        type=int,
        default=8,
        help="decisions in each sup|A*| roll-out (default 8)",
    )
    horizon.add_argument(
        "--train-seeds",
        type=int,
        default=1,
        help="K: train BC and DAgger K times per H on disjoint training seeds; intervals resample them",
    )
    add_executor_options(horizon, workers=2)
    horizon.add_argument("--seed", type=int, default=0, help="bootstrap seed")
    horizon.add_argument("--out", required=True, metavar="DIR")
    add_output_options(horizon)
    horizon.set_defaults(run=_cmd_horizon)

    budget = kinds.add_parser(
        "budget", help="collision rate and cost against expert labels and compute, per learner"
    )
    budget.add_argument("scenario", metavar="SCENARIO")
    budget.add_argument("--budgets", required=True, help="expert labels per learner, e.g. 2000,4000,8000")
    budget.add_argument("--train-seeds", type=int, default=3, help="K training runs per budget (default 3)")
    budget.add_argument(
        "--eval-episodes", type=int, default=200, help="N, the same for every student (default 200)"
    )
    budget.add_argument("--rounds", type=int, default=2, help="DAgger rounds (default 2)")
    budget.add_argument(
        "--learners",
        default="bc,dagger,hg-dagger,exp-weights,query-dagger",
        help="which learners (default: all)",
    )
    add_executor_options(budget, workers=2)
    budget.add_argument("--seed", type=int, default=0, help="bootstrap seed")
    budget.add_argument("--out", required=True, metavar="DIR")
    add_output_options(budget)
    budget.set_defaults(run=_cmd_budget)
