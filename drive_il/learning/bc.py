"""Behaviour cloning: maximum likelihood on the expert's labels, argmax sum log pi(a|s).

The losses are small pure functions over tensors; :func:`train_student` runs
minibatch Adam on them with a validation split by episode and early stopping on
the validation loss, and returns the best epoch's student with its curves.
DAgger calls the same function on the aggregated data of all rounds
(follow-the-leader).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import torch

from drive_il.config import Scenario
from drive_il.errors import PolicyError
from drive_il.jobs import files
from drive_il.learning.features import check_feature_map, default_feature_map, featurize
from drive_il.learning.students import (
    LOG_STD_RANGE,
    N_META_ACTIONS,
    Normalizer,
    Student,
    StudentNet,
    action_to_unit,
)
from drive_il.recording.dataset import Dataset
from drive_il.sim.actions import ActionSpace

ATANH_CLIP = 0.999
"""Targets at exactly +-1 have no pre-tanh value; they are pulled in to this."""


def cross_entropy_loss(logits: torch.Tensor, labels: torch.Tensor, weights: torch.Tensor) -> torch.Tensor:
    """Weighted mean negative log-likelihood of categorical labels ``(B,)`` under ``logits`` ``(B, A)``."""
    nll = torch.nn.functional.cross_entropy(logits, labels, reduction="none")
    return (nll * weights).sum() / weights.sum().clamp_min(1e-8)


def squashed_gaussian_nll(
    out: torch.Tensor, targets_unit: torch.Tensor, weights: torch.Tensor
) -> torch.Tensor:
    """Weighted mean NLL of actions in [-1, 1]^2 under a tanh-squashed diagonal Gaussian.

    ``out`` is ``(B, 4)``: pre-tanh means and log-stds. The tanh Jacobian does not depend
    on the parameters, so the pre-tanh Gaussian likelihood of ``atanh(target)`` has the same
    maximiser and is what is minimised.
    """
    mean, log_std = out[:, :2], out[:, 2:].clamp(*LOG_STD_RANGE)
    z = torch.atanh(targets_unit.clamp(-ATANH_CLIP, ATANH_CLIP))
    nll = 0.5 * ((z - mean) / log_std.exp()) ** 2 + log_std + 0.5 * math.log(2 * math.pi)
    return (nll.sum(dim=1) * weights).sum() / weights.sum().clamp_min(1e-8)


def safety_loss(risk_logits: torch.Tensor, collides: torch.Tensor, weights: torch.Tensor) -> torch.Tensor:
    """Weighted mean binary cross-entropy of collision logits ``(B, A)`` against the expert's flags.

    ``collides`` holds 1 (the expert's best plan starting with that action collides), 0, or -1
    (unknown: skipped); samples with no known flag do not count.
    """
    known = (collides >= 0).float()
    bce = torch.nn.functional.binary_cross_entropy_with_logits(
        risk_logits, collides.clamp_min(0.0), reduction="none"
    )
    per_sample = (bce * known).sum(dim=1) / known.sum(dim=1).clamp_min(1.0)
    counted = (known.sum(dim=1) > 0).float() * weights
    return (per_sample * counted).sum() / counted.sum().clamp_min(1e-8)


def agreement(
    outputs: np.ndarray, labels: np.ndarray, space: ActionSpace, *, tolerance: float = 0.2
) -> float:
    """Share of samples where the student's action matches the label.

    Discrete: the argmax equals the label (for ``(B, A)`` soft targets or action scores, their
    argmax: the best action). Continuous: both unit-scaled components are within
    ``tolerance`` of the label's. This is the 0/1 loss DAgger's analysis is about.
    """
    if len(labels) == 0:
        return math.nan
    if space is ActionSpace.DISCRETE_META:
        best = labels.argmax(axis=1) if labels.ndim == 2 else labels
        return float((outputs.argmax(axis=1) == best).mean())
    return float((np.abs(np.tanh(outputs[:, :2]) - labels) <= tolerance).all(axis=1).mean())


@dataclass(frozen=True)
class Objective:
    """A training loss other than the likelihood: targets built from a data set, and the loss on them.

    ``loss(outputs, targets, weights)`` is a weighted mean like :func:`cross_entropy_loss`; for the
    agreement curves, ``targets`` are ``(B, A)`` scores whose argmax is the best action.
    """

    name: str
    targets: Callable[[Dataset], np.ndarray]
    loss: Callable[[torch.Tensor, torch.Tensor, torch.Tensor], torch.Tensor]


@dataclass(frozen=True)
class TrainResult:
    student: Student
    curves: dict[str, list[float]]
    best_epoch: int
    val_loss: float
    val_agreement: float
    train_samples: int

    def save(self, folder: str | Path) -> Path:
        """The student folder with its training curves, written atomically as one folder."""
        with files.folder(folder) as partial:
            self.student.write_into(partial)
            files.write_json(partial / "curves.json", self.curves)
        return Path(folder)


def decisive_weights(data: Dataset, extra: float) -> np.ndarray:
    """``(N,)`` float32 sample weights: ``data.weight``, times ``1 + extra`` on decisive states.

    A state is decisive when the expert's plans judge some of its actions to collide and others
    not (``label_collides`` holds both a 1 and a 0): there a wrong choice crashes, elsewhere it
    costs a little speed. Likelihood alone weighs both alike.
    """
    flags = data.label_collides
    decisive = (flags == 1).any(axis=1) & (flags == 0).any(axis=1)
    return (data.weight * np.where(decisive, 1.0 + extra, 1.0)).astype(np.float32)


def targets_of(data: Dataset, scenario: Scenario) -> np.ndarray:
    """The labels in the student's output space: meta-action indices or unit-scaled controls."""
    if scenario.action.space is ActionSpace.DISCRETE_META:
        return data.label_meta.astype(np.int64)
    return action_to_unit(data.label_continuous.astype(np.float64), scenario.action).astype(np.float32)


def _device(name: str) -> torch.device:
    if name.startswith("cuda") and not torch.cuda.is_available():
        raise PolicyError(f"student.device: {name} requested but torch sees no CUDA device")
    return torch.device(name)


def train_student(
    data: Dataset,
    *,
    scenario: Scenario,
    name: str,
    on_epoch: Callable[[int, dict[str, float]], None] | None = None,
    objective: Objective | None = None,
) -> TrainResult:
    """Fit a student to ``data``'s expert labels; early-stopped on a by-episode validation split.

    ``objective`` replaces maximum likelihood with another per-sample loss over other targets
    (AggreVaTe's cost-sensitive loss); the default is the behaviour-cloning likelihood. With
    ``student.ensemble`` K > 1, K networks are fitted exactly as K students with network seeds
    ``seed``, ..., ``seed + K - 1`` would be (each its own validation split) and drive as one; the
    curves and validation figures are the first network's, the card lists every member's.
    """
    config = scenario.student
    if config.ensemble == 1:
        return _train_network(data, scenario=scenario, name=name, on_epoch=on_epoch, objective=objective)
    fits = []
    for m in range(config.ensemble):
        member = config.model_copy(update={"seed": config.seed + m, "ensemble": 1})
        fits.append(_train_network(data, scenario=scenario.model_copy(update={"student": member}),
                                   name=f"{name} member {m}", on_epoch=on_epoch, objective=objective))  # fmt: skip
    first = fits[0]
    card = {**first.student.card, "members": [r.student.card["training"] for r in fits]}
    student = replace(first.student, members=tuple(r.student.members[0] for r in fits), name=name, card=card,
                      ensemble_veto=config.ensemble_veto)  # fmt: skip
    return replace(first, student=student)


def _train_network(
    data: Dataset,
    *,
    scenario: Scenario,
    name: str,
    on_epoch: Callable[[int, dict[str, float]], None] | None,
    objective: Objective | None,
) -> TrainResult:
    """:func:`train_student` for one network."""
    config = scenario.student
    space = scenario.action.space
    if len(data) == 0:
        raise PolicyError(f"{name}: no labelled samples to learn from")
    if data.action_space != space.value:
        raise PolicyError(
            f"{name}: the logs hold {data.action_space} labels, scenario {scenario.name} is {space.value}"
        )
    rng = np.random.default_rng(config.seed)
    torch.manual_seed(config.seed)
    train, val = (
        data.split_by_episode(config.validation_fraction, rng) if len(data.episodes) > 1 else (data, data)
    )
    if len(val) == 0:
        val = train
    feature_map = config.features or default_feature_map(data.spec, decision_hz=scenario.timing.decision_hz)
    check_feature_map(feature_map, data.spec, name=name)
    normalizer = Normalizer.fit(featurize(train.observations, feature_map, train.history))
    device = _device(config.device)

    def tensors_of(part: Dataset, norm: Normalizer) -> tuple[torch.Tensor, ...]:
        """(inputs, targets, weights, collision flags) of ``part`` on ``device``."""
        return tuple(
            torch.as_tensor(t, device=device)
            for t in (
                norm(featurize(part.observations, feature_map, part.history)),
                objective.targets(part) if objective else targets_of(part, scenario),
                decisive_weights(part, config.decisive_weight),
                part.label_collides.astype(np.float32),
            )
        )

    split = {"train": tensors_of(train, normalizer), "val": tensors_of(val, normalizer)}
    tensors = {k: v[:3] for k, v in split.items()}
    collides = {k: v[3] for k, v in split.items()}
    inputs = int(normalizer.mean.shape[0])
    safety = (
        config.safety_head and space is ActionSpace.DISCRETE_META and bool((data.label_collides >= 0).any())
    )
    width = N_META_ACTIONS if space is ActionSpace.DISCRETE_META else 4
    loss_fn = cross_entropy_loss if space is ActionSpace.DISCRETE_META else squashed_gaussian_nll
    if objective is not None:
        loss_fn = objective.loss

    def fresh() -> tuple[StudentNet, torch.optim.Optimizer, torch.Generator]:
        """A network, its optimiser and its shuffling generator, all from the network seed."""
        torch.manual_seed(config.seed)
        net = StudentNet(inputs=inputs, hidden=config.hidden, space=space, safety_head=safety).to(device)
        optimiser = torch.optim.Adam(
            net.parameters(), lr=config.learning_rate, weight_decay=config.weight_decay
        )
        return net, optimiser, torch.Generator(device="cpu").manual_seed(config.seed)

    def one_epoch(net, optimiser, shuffle, x, y, w, c) -> None:
        net.train()
        order = torch.randperm(len(x), generator=shuffle).to(device)
        for start in range(0, len(x), config.batch_size):
            idx = order[start : start + config.batch_size]
            out = net(x[idx])
            loss = loss_fn(out[:, :width], y[idx], w[idx])
            if safety:
                loss = loss + config.safety_weight * safety_loss(out[:, width:], c[idx], w[idx])
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()

    net, optimiser, shuffle = fresh()
    curves: dict[str, list[float]] = {
        "train_loss": [],
        "val_loss": [],
        "train_agreement": [],
        "val_agreement": [],
        **({"val_safety_loss": [], "val_safety_accuracy": []} if safety else {}),
    }
    best = (math.inf, 0, None)
    for epoch in range(config.epochs):
        one_epoch(net, optimiser, shuffle, *split["train"])
        stats = _evaluate(net, tensors, loss_fn, space, width)
        if safety:
            stats.update(_safety_stats(net, tensors, collides, width))
        for key, value in stats.items():
            curves[key].append(value)
        if on_epoch is not None:
            on_epoch(epoch, stats)
        # Stop on the objective being trained: the safety head keeps improving after the
        # likelihood has turned, and its misses are what crash a student.
        criterion = stats["val_loss"] + (config.safety_weight * stats["val_safety_loss"] if safety else 0.0)
        if criterion < best[0] - 1e-6:
            best = (criterion, epoch, {k: v.detach().clone() for k, v in net.state_dict().items()})
        elif epoch - best[1] >= config.patience:
            break
    # With one episode there is nothing held out (val is train), so there is nothing to refit on either.
    refitted = config.refit and best[2] is not None and val is not train
    if refitted:
        # The held-out episodes chose the epoch count; now they are labels too. A fresh network from
        # the same seed on every episode, for that many epochs (the curves stay the first pass's).
        normalizer = Normalizer.fit(featurize(data.observations, feature_map, data.history))
        everything = tensors_of(data, normalizer)
        net, optimiser, shuffle = fresh()
        for _ in range(best[1] + 1):
            one_epoch(net, optimiser, shuffle, *everything)
        if not all(bool(torch.isfinite(p).all()) for p in net.parameters()):
            raise PolicyError(f"{name}: the refit on every episode diverged (non-finite weights)")
        best = (best[0], best[1], {k: v.detach().clone() for k, v in net.state_dict().items()})
    if best[2] is None:
        raise PolicyError(f"{name}: training diverged (the validation loss was never finite)")
    net.load_state_dict(best[2])
    card = {
        "training": {
            "samples": len(data) if refitted else len(train),
            "validation_samples": len(val),
            "refit_on_every_episode": refitted,  # then the validation figures are the first pass's
            "sensor_draws": len(np.unique(data.draw)),  # rows per labelled state (student.sensor_draws)
            "episodes": len(data.episodes),
            "sources": [{"path": p, "sha256": h} for p, h in data.sources],
            # with the sources, what rebuilds the data set: every episode's seed, and the rounds they came from
            "seeds": sorted({int(x) for x in np.unique(data.seed)}),
            "rounds": sorted({int(x) for x in np.unique(data.round)}),
            "network_seed": scenario.student.seed,
            "best_epoch": best[1],
            "val_loss": curves["val_loss"][best[1]],
            "val_objective": best[0],
            "val_agreement": curves["val_agreement"][best[1]],
        },
        "objective": objective.name if objective else "likelihood",
        "scenario": scenario.name,
        "scenario_hash": scenario.content_hash(),
    }
    student = Student.from_net(
        net,
        spec=data.spec,
        action=scenario.action,
        normalizer=normalizer,
        name=name,
        card=card,
        feature_map=feature_map,
        safety_threshold=config.safety_threshold if safety else None,
        lane_change_threshold=config.lane_change_threshold if safety else None,
    )
    return TrainResult(
        student=student,
        curves=curves,
        best_epoch=best[1],
        val_loss=curves["val_loss"][best[1]],
        val_agreement=curves["val_agreement"][best[1]],
        train_samples=len(data) if refitted else len(train),
    )


@torch.no_grad()
def _evaluate(net: StudentNet, tensors, loss_fn, space: ActionSpace, width: int) -> dict[str, float]:
    net.eval()
    out = {}
    for split, (x, y, w) in tensors.items():
        logits = net(x)[:, :width]
        out[f"{split}_loss"] = float(loss_fn(logits, y, w))
        out[f"{split}_agreement"] = agreement(logits.cpu().numpy(), y.cpu().numpy(), space)
    return out


@torch.no_grad()
def _safety_stats(net: StudentNet, tensors, collides, width: int) -> dict[str, float]:
    """Validation loss and accuracy of the safety head on the known collision flags."""
    x, _, w = tensors["val"]
    risk, flags = net(x)[:, width:], collides["val"]
    known = flags >= 0
    correct = ((risk > 0).float() == flags)[known]
    return {
        "val_safety_loss": float(safety_loss(risk, flags, w)),
        "val_safety_accuracy": float(correct.float().mean()) if correct.numel() else math.nan,
    }
