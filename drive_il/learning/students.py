"""Cheap-sensor students: torch networks to train, compiled forward passes to drive, folders to share.

A student sees only its sensor's float32 array (``observes = SENSOR``); the
roll-out loop never hands it the World. Observation normalisation is part of the
policy, so a saved student drives exactly as it was validated.

Training uses torch; driving uses a float32 copy of the weights in one compiled call
(:mod:`drive_il.learning.kernels`), because at batch size 1 a torch call costs tens of
microseconds and even numpy's per-call overhead dominates, and cheapness at test time is
the point of a student. Batch methods (:meth:`Student.decisions`) stay in numpy.

Saved as a folder: ``weights.safetensors`` (no pickle) and ``card.json`` (sensor
spec, action spec, normalisation, architecture, training data with hashes,
scenario hash, metrics). Loading into a scenario whose sensor or action space
differs is refused with a message naming both.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

import numpy as np
import torch
from pydantic import ValidationError
from safetensors.numpy import load as load_tensors
from safetensors.numpy import save as save_tensors
from torch import nn

from drive_il import __version__
from drive_il.config import ActionConfig, Scenario, tracking_rate_problem
from drive_il.config_student import EnsembleVeto
from drive_il.errors import PolicyError
from drive_il.jobs import files
from drive_il.learning import kernels
from drive_il.learning.features import FeatureMap, featurize, tracks
from drive_il.learning.veto import META_ACTIONS, N_META_ACTIONS, combine_members, per_action_thresholds, veto
from drive_il.policies.base import Observes, Policy
from drive_il.rollout.decision import Decision, Driver
from drive_il.sensors.spec import FeatureSpec
from drive_il.sim.actions import Action, ActionSpace, ContinuousAction, MetaAction

CARD_VERSION = 2
"""2: the card may carry ``ensemble_veto`` and ``lane_change_threshold``, which an older reader would drop and so
drive another veto; a card without them is still written as version 1."""
_VETO_KEYS = ("ensemble_veto", "lane_change_threshold")
_META_DECISIONS = {a: Decision(action=a, driver=Driver.STUDENT) for a in META_ACTIONS}
"""A student's meta-action decisions, built once: a :class:`Decision` is immutable, and building one
on caches the simulator has just cold costs more than the network (2 us warm, about 9 us cold)."""
LOG_STD_RANGE = (-5.0, 2.0)


MAX_MEMBERS = 8
"""The most networks an ensemble student holds (the C kernel's limit)."""


def member_prefix(index: int, members: int) -> str:
    """Tensor-name prefix of member ``index`` in ``weights.safetensors``: none for a single network (the
    format before ensembles), ``member{index}.`` in an ensemble."""
    return "" if members == 1 else f"member{index}."


def head_width(space: ActionSpace, *, safety_head: bool) -> int:
    """Outputs of the last layer: 5 logits (+ 5 collision logits with a safety head), or 2 means + 2 log-stds."""
    if space is ActionSpace.DISCRETE_META:
        return N_META_ACTIONS * (2 if safety_head else 1)
    return 4


class StudentNet(nn.Module):
    """MLP over the normalised, flattened observation.

    Discrete: logits over the 5 meta-actions (categorical head). Continuous: mean and
    log-std of a Gaussian over the pre-tanh action in [-1, 1]^2 (tanh-squashed head).
    """

    def __init__(
        self, *, inputs: int, hidden: tuple[int, ...], space: ActionSpace, safety_head: bool = False
    ) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        width = inputs
        for h in hidden:
            layers += [nn.Linear(width, h), nn.Tanh()]
            width = h
        self.body = nn.Sequential(*layers)
        self.head = nn.Linear(width, head_width(space, safety_head=safety_head))
        self.space = space

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.head(self.body(x))


@dataclass(frozen=True)
class Normalizer:
    """Per-feature standardisation fitted on the training observations (flattened)."""

    mean: np.ndarray
    std: np.ndarray

    @classmethod
    def fit(cls, observations: np.ndarray) -> Normalizer:
        flat = observations.reshape(len(observations), -1).astype(np.float64)
        return cls(
            mean=flat.mean(axis=0).astype(np.float32),
            std=np.maximum(flat.std(axis=0), 1e-3).astype(np.float32),
        )

    def __call__(self, observations: np.ndarray) -> np.ndarray:
        flat = observations.reshape(len(observations), -1)
        return ((flat - self.mean) / self.std).astype(np.float32)


def action_to_unit(action: ContinuousAction | np.ndarray, config: ActionConfig) -> np.ndarray:
    """Physical (acceleration, steering) to [-1, 1]^2, the student's continuous output space."""
    a = np.asarray(
        [action.acceleration_mps2, action.steering_rad] if isinstance(action, ContinuousAction) else action,
        float,
    )
    lows, highs = (np.asarray(b) for b in config.bounds)
    return np.clip(2 * (a - lows) / (highs - lows) - 1, -1, 1)


def unit_to_action(unit: np.ndarray, config: ActionConfig) -> ContinuousAction:
    lows, highs = (np.asarray(b) for b in config.bounds)
    a = lows + (np.clip(unit, -1, 1) + 1) * 0.5 * (highs - lows)
    return ContinuousAction(float(a[0]), float(a[1]))


def _network(layers: list[tuple[np.ndarray, np.ndarray]], x: np.ndarray) -> np.ndarray:
    """One folded network's head outputs for a batch of features ``(B, F)``."""
    last = len(layers) - 1
    for k, (w, b) in enumerate(layers):
        x = x @ w
        x += b
        if k < last:
            np.tanh(x, out=x)  # in place: at batch 1 every allocation is a visible share of the time
    return x


@dataclass(frozen=True)
class Member:
    """One network of a student: its input normalisation and its ``(W (in, out), b (out,))`` layers."""

    normalizer: Normalizer
    weights: list[tuple[np.ndarray, np.ndarray]]

    def folded(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """float32 layers with the normalisation folded into the first: one matrix product fewer per decision."""
        w, b = self.weights[0]
        scale = (1.0 / self.normalizer.std).astype(np.float32)
        fused_w = (w * scale[:, None]).astype(np.float32)
        fused_b = (b - (self.normalizer.mean * scale) @ w).astype(np.float32)
        return [
            (fused_w, fused_b),
            *((w.astype(np.float32), b.astype(np.float32)) for w, b in self.weights[1:]),
        ]


@dataclass
class Student(Policy):
    """A trained student: one network (or an ensemble of them), driving through :mod:`drive_il.learning.kernels`.

    ``members``: the networks, each with its own normalisation; an ensemble (meta-actions only) drives on
    :func:`combine_members` of their outputs.
    """

    spec: FeatureSpec
    action: ActionConfig
    members: tuple[Member, ...]
    hidden: tuple[int, ...]
    name: str = "student"
    card: dict = field(default_factory=dict)
    feature_map: FeatureMap = FeatureMap.RAW
    safety_threshold: float | None = None
    """Set when the net has a safety head: vetoed actions (see :func:`veto`)."""
    ensemble_veto: EnsembleVeto = EnsembleVeto.MEAN
    """How an ensemble's members' collision probabilities are combined before the veto (:func:`combine_members`)."""
    lane_change_threshold: float | None = None
    """With a safety head: the veto threshold of the :data:`LANE_CHANGES` instead of ``safety_threshold`` (None: the same)."""

    observes = Observes.SENSOR

    def choose(self, observation: np.ndarray) -> Decision:
        if self._meta:  # the whole decision, features to veto, in one C call that returns a prebuilt Decision
            return self._kernel.choose(observation)
        return Decision(action=self.act(observation), driver=Driver.STUDENT)

    def act(self, observation: np.ndarray) -> Action:
        """The action alone, without its :class:`Decision`."""
        if self._meta:
            return self._kernel.choose(observation).action
        return unit_to_action(np.tanh(self._outputs(observation)[:2]), self.action)

    def _outputs(self, observation: np.ndarray) -> np.ndarray:
        """The head's outputs ``(out,)`` for one observation: lane slots (or the raw array), then the MLP."""
        out = np.empty(self._networks[0][-1][1].shape[0], np.float32)
        self._kernel.outputs(observation, out)
        return out

    def proposal(self, observation: np.ndarray) -> tuple[MetaAction, np.ndarray]:
        """The meta-action :meth:`act` takes, with the head outputs ``(5,)`` or ``(10,)`` behind it (logits,
        then collision logits with a safety head): what a query rule judges the student's confidence by.

        One C call for the outputs; the veto on them is :func:`veto`'s, on a batch of one.
        """
        if not self._meta:
            raise PolicyError(f"{self.name}: a proposal's logits need meta-actions")
        out = self._outputs(observation)
        return META_ACTIONS[int(self._choice(out[None, :])[0])], out

    def __post_init__(self) -> None:
        self._meta = self.action.space is ActionSpace.DISCRETE_META
        if not self.members:
            raise PolicyError(f"{self.name}: a student needs at least one network")
        if len(self.members) > 1 and not self._meta:
            raise PolicyError(
                f"{self.name}: an ensemble needs meta-actions (its heads are averaged as probabilities)"
            )
        self._networks = [m.folded() for m in self.members]
        self._kernel = kernels.make_kernel(
            self._networks,
            features=self.feature_map,
            choices=[_META_DECISIONS[a] for a in META_ACTIONS] if self._meta else (),
            safety_threshold=self.veto_thresholds,
            risk_max=self.ensemble_veto is EnsembleVeto.MAX,
        )

    def reset(self, *, seed: int) -> None:
        self._kernel.reset()

    @property
    def veto_thresholds(self) -> tuple[float, ...] | None:
        """Each meta-action's veto threshold, in ``META_ACTIONS`` order; None without a safety head."""
        if self.safety_threshold is None:
            return None
        return per_action_thresholds(self.safety_threshold, lane=self.lane_change_threshold)

    @property
    def folded_networks(self) -> list[list[tuple[np.ndarray, np.ndarray]]]:
        """Every member's float32 ``(W (in, out), b (out,))`` layers it drives with, the normalisation folded
        into the first."""
        return [list(layers) for layers in self._networks]

    def forward(self, observations: np.ndarray, history: np.ndarray | None = None) -> np.ndarray:
        """Head outputs for a batch ``(B, *spec.shape)``: logits, or (mean, log_std) pre-tanh.

        ``history``: each sample's earlier observations (see :func:`featurize`).
        """
        out = self._mlp(featurize(observations, self.feature_map, history))
        return out[:, :N_META_ACTIONS] if self.action.space is ActionSpace.DISCRETE_META else out

    def decisions(self, observations: np.ndarray, history: np.ndarray | None = None) -> np.ndarray:
        """The meta-actions ``(B,)`` the student takes on a batch, veto included: what it does when it drives.

        The batch twin of :meth:`act` and :func:`veto`, for agreement with the expert's labels.
        """
        return self._choice(self._mlp(featurize(observations, self.feature_map, history)))

    def _choice(self, out: np.ndarray) -> np.ndarray:
        """Meta-action indices ``(B,)`` from head outputs ``(B, 5|10)``: the best logit, through :func:`veto`
        with a safety head."""
        logits = out[:, :N_META_ACTIONS]
        if self.safety_threshold is None:
            return logits.argmax(axis=1)
        return veto(logits, out[:, N_META_ACTIONS:], threshold=self.veto_thresholds)

    def collision_logits(self, observations: np.ndarray, history: np.ndarray | None = None) -> np.ndarray:
        """The safety head's ``(B, 5)`` logits that each meta-action's best plan collides."""
        if self.safety_threshold is None:
            raise PolicyError(f"{self.name}: this student has no safety head")
        return self._mlp(featurize(observations, self.feature_map, history))[:, N_META_ACTIONS:]

    def _mlp(self, x: np.ndarray) -> np.ndarray:
        if len(self._networks) == 1:
            return _network(self._networks[0], x)
        return combine_members([_network(layers, x) for layers in self._networks], veto=self.ensemble_veto)

    @classmethod
    def from_net(
        cls,
        net: StudentNet,
        *,
        spec: FeatureSpec,
        action: ActionConfig,
        normalizer: Normalizer,
        name: str,
        card: dict,
        feature_map: FeatureMap = FeatureMap.RAW,
        safety_threshold: float | None = None,
        lane_change_threshold: float | None = None,
    ) -> Student:
        linears = [m for m in net.modules() if isinstance(m, nn.Linear)]
        weights = [
            (m.weight.detach().cpu().numpy().T.copy(), m.bias.detach().cpu().numpy().copy()) for m in linears
        ]
        hidden = tuple(w.shape[1] for w, _ in weights[:-1])
        return cls(
            spec=spec,
            action=action,
            members=(Member(normalizer=normalizer, weights=weights),),
            hidden=hidden,
            name=name,
            card=card,
            feature_map=feature_map,
            safety_threshold=safety_threshold,
            lane_change_threshold=lane_change_threshold,
        )

    # ------------------------------------------------------------------ saving and loading

    def save(self, folder: str | Path) -> Path:
        """Write the student folder atomically (built under a hidden name, then renamed into place)."""
        with files.folder(folder) as partial:
            self.write_into(partial)
        return Path(folder)

    def write_into(self, folder: Path) -> None:
        """``weights.safetensors`` and ``card.json`` into an existing folder (:meth:`save` makes it atomic)."""
        tensors = {}
        for m, member in enumerate(self.members):
            prefix = member_prefix(m, len(self.members))
            tensors[f"{prefix}norm.mean"] = member.normalizer.mean
            tensors[f"{prefix}norm.std"] = member.normalizer.std
            for k, (w, b) in enumerate(member.weights):
                tensors[f"{prefix}layer{k}.weight"] = np.ascontiguousarray(w, np.float32)
                tensors[f"{prefix}layer{k}.bias"] = np.ascontiguousarray(b, np.float32)
        files.write_bytes(folder / "weights.safetensors", save_tensors(tensors))
        veto_keys = {}  # this student's veto, never a loaded card's (the keys are dropped from it below)
        if len(self.members) > 1:
            veto_keys["ensemble_veto"] = self.ensemble_veto.value
        if self.lane_change_threshold is not None:
            veto_keys["lane_change_threshold"] = self.lane_change_threshold
        card = {
            **{k: v for k, v in self.card.items() if k not in _VETO_KEYS},
            "card_version": CARD_VERSION if veto_keys else 1,
            "drive_il_version": __version__,
            "name": self.name,
            "architecture": self._architecture(),
            "features": self.feature_map.value,
            "safety_threshold": self.safety_threshold,
            **veto_keys,
            "sensor_spec": self.spec.to_json(),
            "action": self.action.model_dump(mode="json"),
        }
        files.write_json(folder / "card.json", files.json_safe(card), indent=2, sort_keys=True)

    def _architecture(self) -> dict:
        """The card's architecture; ``members`` only for an ensemble, so a single network's card is as before."""
        architecture = {"kind": "mlp", "hidden": list(self.hidden), "activation": "tanh"}
        if len(self.members) > 1:
            architecture["members"] = len(self.members)
        return architecture

    @classmethod
    def load(cls, folder: str | Path, *, scenario: Scenario | None = None) -> Student:
        """The student saved in ``folder``; with ``scenario``, refused unless it fits that scenario."""
        return StudentFiles.read(folder).load(scenario=scenario)

    def check_fits(self, scenario: Scenario, *, source: str) -> None:
        """Refuse a scenario whose sensor or action space is not the one this student learned."""
        from drive_il.sensors import make_sensor

        theirs = make_sensor(scenario.sensor).spec
        if theirs != self.spec:
            ours_says, theirs_says = _spec_summary(self.spec), _spec_summary(theirs)
            if ours_says == theirs_says:  # same settings: the sensor's output layout changed since
                ours_says += f" with output {tuple(self.spec.shape)} ({self.spec.fingerprint()[:12]})"
                theirs_says += f" with output {tuple(theirs.shape)} ({theirs.fingerprint()[:12]})"
            raise PolicyError(
                f"{source}: trained for sensor {ours_says}, but scenario {scenario.name} uses {theirs_says}"
            )
        if scenario.action.space is not self.action.space:
            raise PolicyError(
                f"{source}: trained for {self.action.space.value} actions, scenario {scenario.name} uses "
                f"{scenario.action.space.value}"
            )
        if tracks(self.feature_map) and scenario.timing.decision_hz != 1:
            raise PolicyError(f"{source}: {tracking_rate_problem(scenario.timing.decision_hz)}")


def check_tensors(
    weights: Sequence[tuple[np.ndarray, np.ndarray]],
    normalizer: Normalizer,
    *,
    spec: FeatureSpec,
    feature_map: FeatureMap,
    hidden: tuple[int, ...],
    head: int,
    source: str,
    prefix: str = "",
) -> None:
    """Refuse tensors a student cannot drive with, before any arithmetic on them.

    Every tensor float32 (as :meth:`Student.save` writes them: an int64 layer would be
    multiplied without complaint and drive nonsense) and finite; the layers chaining from the
    feature size through ``hidden`` to the ``head`` outputs; the normalisation one value per feature.
    """
    named = {f"{prefix}norm.mean": normalizer.mean, f"{prefix}norm.std": normalizer.std}
    named |= {
        f"{prefix}layer{k}.{part}": t
        for k, (w, b) in enumerate(weights)
        for part, t in (("weight", w), ("bias", b))
    }
    for name, tensor in named.items():
        if tensor.dtype != np.float32:
            raise PolicyError(f"{source}: {name} is {tensor.dtype}, drive-il students are float32")
        if not np.isfinite(tensor).all():
            raise PolicyError(f"{source}: {name} holds NaN or infinite values")
    probe = featurize(np.zeros((1, *spec.shape), np.float32), feature_map).shape[1]
    widths = [probe, *hidden, head]
    for k, (w, b) in enumerate(weights):
        if w.shape != (widths[k], widths[k + 1]) or b.shape != (widths[k + 1],):
            hint = (
                f" (this drive-il computes {probe} {feature_map.value} features from the sensor;"
                " a policy saved by a version with other features must be retrained)"
                if k == 0 and w.shape[1:] == (widths[1],)
                else ""
            )
            raise PolicyError(
                f"{source}: {prefix}layer {k} has shape {w.shape}, the card's architecture needs "
                f"{(widths[k], widths[k + 1])}{hint}"
            )
    for name, tensor in (("norm.mean", normalizer.mean), ("norm.std", normalizer.std)):
        if tensor.shape != (probe,):
            raise PolicyError(
                f"{source}: {prefix}{name} has shape {tensor.shape}, the sensor gives {probe} features"
            )
    if (normalizer.std <= 0).any():
        raise PolicyError(f"{source}: {prefix}norm.std has values <= 0")


def _spec_summary(spec: FeatureSpec) -> str:
    return f"{spec.sensor} {dict(spec.params)}"


@dataclass(frozen=True, kw_only=True)
class StudentFiles:
    """A saved student's two files, read into memory.

    What a policy factory carries to its workers instead of a folder path: a worker on another
    machine (a Ray cluster) builds the student from these bytes, with no shared filesystem.
    """

    folder: str
    card: bytes
    weights: bytes

    @classmethod
    def read(cls, folder: str | Path) -> StudentFiles:
        folder = Path(folder)
        card_path, weights_path = folder / "card.json", folder / "weights.safetensors"
        if not card_path.is_file() or not weights_path.is_file():
            raise PolicyError(f"{folder}: not a student folder (needs card.json and weights.safetensors)")
        return cls(folder=str(folder), card=card_path.read_bytes(), weights=weights_path.read_bytes())

    def load(self, *, scenario: Scenario | None = None) -> Student:
        """The student; with ``scenario``, refused unless its sensor and action space are the scenario's."""
        folder = Path(self.folder)
        card_path, weights_path = folder / "card.json", folder / "weights.safetensors"
        try:
            card = json.loads(self.card.decode("utf-8"))
        except json.JSONDecodeError as exc:
            raise PolicyError(f"{card_path}: invalid JSON at line {exc.lineno}: {exc.msg}") from None
        except UnicodeDecodeError:
            raise PolicyError(f"{card_path}: not UTF-8 text") from None
        if not isinstance(card, dict) or not isinstance(card.get("card_version", 0), int):
            raise PolicyError(f"{card_path}: expected a JSON object with an integer card_version")
        if card.get("card_version", 0) > CARD_VERSION:
            raise PolicyError(
                f"{card_path}: card_version {card['card_version']} is newer than this drive-il reads"
            )
        try:
            spec = FeatureSpec.from_json(card["sensor_spec"])
            action = ActionConfig.model_validate(card["action"])
            hidden = tuple(int(h) for h in card["architecture"]["hidden"])
            n_members = int(card["architecture"].get("members", 1))
            if not 1 <= n_members <= MAX_MEMBERS:
                raise ValueError(f"architecture.members {n_members} is not 1 to {MAX_MEMBERS}")
            feature_map = FeatureMap(card.get("features", FeatureMap.RAW.value))
            threshold = card.get("safety_threshold")
            ensemble_veto = EnsembleVeto(card.get("ensemble_veto", EnsembleVeto.MEAN.value))
            lane = card.get("lane_change_threshold")
            if lane is not None and (threshold is None or not 0.0 < float(lane) < 1.0):
                raise ValueError(f"lane_change_threshold {lane} is not in (0, 1) beside a safety_threshold")
            if threshold is not None and not 0.0 < float(threshold) < 1.0:
                raise ValueError(f"safety_threshold {threshold} is not in (0, 1)")
        except ValidationError as exc:  # the card's action section: its first problem, on one line
            first = exc.errors()[0]
            where = ".".join(["action", *(str(p) for p in first["loc"])])
            raise PolicyError(f"{card_path}: malformed card ({where}: {first['msg']})") from None
        except (KeyError, ValueError, TypeError, AttributeError) as exc:
            raise PolicyError(f"{card_path}: malformed card ({type(exc).__name__}: {exc})") from None
        try:
            tensors = load_tensors(self.weights)
        except Exception as exc:
            raise PolicyError(f"{weights_path}: unreadable weights ({exc})") from None
        layers = len(hidden) + 1
        head = head_width(action.space, safety_head=threshold is not None)
        members = []
        for m in range(n_members):
            prefix = member_prefix(m, n_members)
            try:
                weights = [
                    (tensors[f"{prefix}layer{k}.weight"], tensors[f"{prefix}layer{k}.bias"])
                    for k in range(layers)
                ]
                normalizer = Normalizer(mean=tensors[f"{prefix}norm.mean"], std=tensors[f"{prefix}norm.std"])
            except KeyError as exc:
                raise PolicyError(f"{weights_path}: missing tensor {exc}") from None
            check_tensors(weights, normalizer, spec=spec, feature_map=feature_map, hidden=hidden, head=head,
                          source=str(weights_path), prefix=prefix)  # fmt: skip
            members.append(Member(normalizer=normalizer, weights=weights))
        student = Student(spec=spec, action=action, members=tuple(members), hidden=hidden,
                          name=str(card.get("name", folder.name)), card=card, feature_map=feature_map,
                          safety_threshold=None if threshold is None else float(threshold),
                          ensemble_veto=ensemble_veto, lane_change_threshold=None if lane is None else float(lane))  # fmt: skip
        if scenario is not None:
            student.check_fits(scenario, source=str(folder))
        return student


def load_student_policy(files: StudentFiles, scenario: Scenario) -> Student:
    """Module-level (picklable) factory body for a saved student (``--policy PATH``)."""
    return files.load(scenario=scenario)


def student_factory(folder: str | Path) -> partial[Student]:
    """A picklable policy factory for the student in ``folder``, read now, so that it drives anywhere."""
    return partial(load_student_policy, StudentFiles.read(folder))
