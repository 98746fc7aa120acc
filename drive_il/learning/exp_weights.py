"""DAgger with exponential weights over a finite policy class: the lecture's textbook instantiation.

The class is K fixed students (``--pool DIR...``, or K bootstrap resamples of the demonstrations
trained with K seeds). Round t = 1..T:

1. draw pi^t ~ w_t (a policy, not a mixture: the states must come from d^{pi^t});
2. pi^t drives ``episodes_per_round`` episodes (beta = 0; the scenario's takeover gate still
   guards them), the expert labels every visited state, the roll-outs go to ``round_t`` logs;
3. full information: every member i's 0/1 loss on those states, l_t(i) = share of the states
   where its action differs from the expert's label, read back from the logs;
4. Hedge: w_{t+1}(i) proportional to w_t(i) exp(-eta l_t(i)), with eta = sqrt(8 ln K / T),
   the rate of the standard bound Regret_T <= sqrt(T ln K / 2) for losses in [0, 1]
   (Cesa-Bianchi and Lugosi, Prediction, Learning, and Games, Thm 2.2).

The lecture's guarantee (1) is for *some* iterate tau: the policy whose own round had the
smallest on-policy loss satisfies E_{d^{pi^tau}} 1{pi^tau(s) != pi*(s)} <= (1/T) sum_t l_t(pi^t)
+ O(sqrt(log K / T)). That iterate is the chosen policy; ``exp_weights.json`` also gives the
final weights' argmax, the per-round weights and losses, the average loss and the
sqrt(ln K / T) term, so a reader sees how loose the bound is at this T.
"""

from __future__ import annotations

import math
import shutil
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from functools import partial
from pathlib import Path

import numpy as np

from drive_il.config import Scenario
from drive_il.errors import ConfigError, Problem
from drive_il.jobs import files
from drive_il.learning.bc import train_student
from drive_il.learning.dagger import agreement_on, decision_seconds, make_mixed
from drive_il.learning.students import Student, StudentFiles
from drive_il.recording.dataset import Dataset, load_dataset
from drive_il.rollout.collection import record_episodes
from drive_il.rollout.executors import Executor
from drive_il.seed_plan import check_plan, dagger_rollouts, demonstrations, round_seeds


def hedge_rate(*, k: int, rounds: int) -> float:
    """eta = sqrt(8 ln K / T): minimises Hedge's regret bound for T rounds of losses in [0, 1]."""
    return math.sqrt(8 * math.log(k) / rounds)


def hedge_update(log_weights: np.ndarray, losses: np.ndarray, *, eta: float) -> np.ndarray:
    """log w_{t+1} = log w_t - eta l_t, renormalised (log-space, so long runs do not underflow)."""
    out = np.asarray(log_weights, np.float64) - eta * np.asarray(losses, np.float64)
    return out - np.logaddexp.reduce(out)


def probabilities(log_weights: np.ndarray) -> np.ndarray:
    p = np.exp(np.asarray(log_weights, np.float64) - np.max(log_weights))
    return p / p.sum()


def regret_term(*, k: int, rounds: int) -> float:
    """sqrt(ln K / T), the O(.) term of the lecture's bound (1)."""
    return math.sqrt(math.log(k) / rounds)


def hedge_bound(*, k: int, rounds: int) -> float:
    """sqrt(ln K / (2T)): Hedge's average-regret bound at eta = sqrt(8 ln K / T)."""
    return math.sqrt(math.log(k) / (2 * rounds))


def best_iterate(own_losses: Sequence[float]) -> int:
    """tau = argmin_t l_t(pi^t): the round whose drawn policy had the smallest on-policy loss."""
    return int(np.argmin(np.asarray(own_losses, np.float64)))


def bootstrap_weights(episode: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Per-sample weights of a by-episode bootstrap resample: how often each sample's episode was drawn."""
    ids = np.unique(episode)
    counts = np.bincount(np.searchsorted(ids, rng.choice(ids, size=len(ids))), minlength=len(ids))
    return counts[np.searchsorted(ids, episode)].astype(np.float32)


@dataclass(frozen=True)
class HedgeRound:
    round: int
    weights: list[float]
    """Probabilities the policy was drawn with."""
    drawn: int
    losses: list[float]
    """Every member's 0/1 loss on the drawn policy's states."""
    own_loss: float
    states: int
    collisions: int
    expert_s: float = 0.0
    """The expert's decision time labelling the round's states [s] (the losses' price)."""


def bootstrap_pool(
    data: Dataset, scenario: Scenario, *, k: int, out_dir: Path, rng: np.random.Generator
) -> list[Path]:
    """K students from by-episode bootstrap resamples of ``data``, each with its own torch seed."""
    folders = []
    for i in range(k):
        sample = replace(data, weight=data.weight * bootstrap_weights(data.episode, rng))
        varied = scenario.model_copy(
            update={"student": scenario.student.model_copy(update={"seed": scenario.student.seed + i})}
        )
        folders.append(train_student(sample, scenario=varied, name=f"pool_{i}").save(out_dir / f"pool_{i}"))
    return folders


def run_exp_weights(
    scenario: Scenario,
    *,
    out_dir: Path,
    demos: list[Path],
    pool: Sequence[Path] = (),
    executor: Executor | None = None,
    on_event: Callable[[str], None] = lambda message: None,
) -> dict:
    """T rounds of Hedge over the pool (see module docstring); writes and returns ``exp_weights.json``."""
    cfg, hedge = scenario.dagger, scenario.exp_weights
    rng = np.random.default_rng(hedge.seed)
    world = scenario.world_hash()
    rollouts = dagger_rollouts(scenario.seeds, cfg)
    if pool and len(pool) < 2:
        raise ConfigError([Problem("--pool", "", "exponential weights needs at least 2 students")])
    demo_data = None if pool else load_dataset(demos, world_hash=world)
    used = [rollouts] if demo_data is None else [demonstrations(np.unique(demo_data.seed).tolist()), rollouts]
    check_plan(used, scenario.seeds, source=scenario.source)
    out_dir.mkdir(parents=True, exist_ok=True)
    if demo_data is None:
        folders = [Path(p) for p in pool]
    else:
        folders = bootstrap_pool(demo_data, scenario, k=hedge.pool_size, out_dir=out_dir, rng=rng)
        on_event(f"pool: {len(folders)} bootstrap students on {len(demo_data)} demonstration labels")
    students = [Student.load(f, scenario=scenario) for f in folders]
    k, rounds = len(students), cfg.rounds
    eta = hedge.learning_rate or hedge_rate(k=k, rounds=rounds)
    log_w = np.full(k, -math.log(k))
    history: list[HedgeRound] = []
    for t in range(1, rounds + 1):
        p = probabilities(log_w)
        drawn = int(rng.choice(k, p=p))
        seeds = round_seeds(rollouts, t, cfg.episodes_per_round)
        factory = partial(make_mixed, StudentFiles.read(folders[drawn]), 0.0)
        chunks = record_episodes(
            scenario, factory, seeds, out_dir / f"round_{t}.mcap", executor=executor, round_=t, beta=0.0
        )
        data = load_dataset([c.path for c in chunks], world_hash=world)
        losses = np.array([1.0 - agreement_on(s, data, scenario) for s in students])
        losses = np.nan_to_num(losses, nan=1.0)
        history.append(
            HedgeRound(
                round=t,
                weights=p.tolist(),
                drawn=drawn,
                losses=losses.tolist(),
                own_loss=float(losses[drawn]),
                states=len(data),
                collisions=sum(r.collided for c in chunks for r in c.records),
                expert_s=decision_seconds([r for c in chunks for r in c.records]),
            )
        )
        log_w = hedge_update(log_w, losses, eta=eta)
        on_event(
            f"round {t}: drew #{drawn} {folders[drawn].parent.name}/{folders[drawn].name} (p={p[drawn]:.2f}), its 0/1 loss {losses[drawn]:.3f} on "
            f"{len(data)} states; weights now {', '.join(f'{w:.2f}' for w in probabilities(log_w))}"
        )
    summary = summarize(history, folders=folders, eta=eta, final=probabilities(log_w))
    chosen = Path(summary["chosen"]["folder"])
    shutil.copytree(chosen, out_dir / "policy_chosen", dirs_exist_ok=True)
    files.write_json(out_dir / "exp_weights.json", summary)
    return summary


def summarize(history: list[HedgeRound], *, folders: Sequence[Path], eta: float, final: np.ndarray) -> dict:
    """The numbers the lecture's bound is about, from the rounds played."""
    k, rounds = len(folders), len(history)
    own = [h.own_loss for h in history]
    cumulative = np.sum([h.losses for h in history], axis=0)
    tau = best_iterate(own)
    return {
        "k": k,
        "rounds": rounds,
        "eta": eta,
        "eta_rule": "sqrt(8 ln K / T) (Hedge, Cesa-Bianchi and Lugosi Thm 2.2)",
        "pool": [str(f) for f in folders],
        "history": [h.__dict__ for h in history],
        "final_weights": final.tolist(),
        "average_loss": float(np.mean(own)),
        "best_fixed_average_loss": float(cumulative.min() / rounds),
        "average_regret": float(np.mean(own) - cumulative.min() / rounds),
        "sqrt_log_k_over_t": regret_term(k=k, rounds=rounds),
        "hedge_expected_regret_bound": hedge_bound(k=k, rounds=rounds),
        "chosen": {
            "rule": "tau = argmin_t l_t(pi^t), the iterate of the lecture's bound (1)",
            "round": history[tau].round,
            "index": history[tau].drawn,
            "folder": str(folders[history[tau].drawn]),
            "own_loss": own[tau],
        },
        "final_argmax": {"index": int(np.argmax(final)), "folder": str(folders[int(np.argmax(final))])},
    }
