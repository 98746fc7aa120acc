"""A finished ``drive-il run`` folder, read once into frozen dataclasses (:func:`load_run`).

The folder holds per-policy evaluations (``eval/<policy>.json``), the DAgger round log
(``rounds.json``) and each round's training curves (``policy_K/curves.json``), the expert's and the
final student's decision time measured alone (``decision_time.json``), BC's agreement with the
expert on held-out expert states (``run.json``'s ``realizability``) and optional GIFs. Everything
the report prints comes from these objects; a malformed file is one :class:`RunFolderError` line
naming the file and the field.
"""

from __future__ import annotations

import enum
import math
import re
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from drive_il.evaluation.bootstrap import episode_ci95
from drive_il.evaluation.metrics import Summary, wilson_interval
from drive_il.evaluation.typed_json import RunFolderError, parse, read_json
from drive_il.experts.on_sensor import NAME as EXPERT_ON_SENSOR

_BC = re.compile(r"bc_(\d+)")
_DAGGER = re.compile(r"dagger_round_(\d+)")


class ClipKind(enum.StrEnum):
    """What an episode clip of the report shows (:mod:`drive_il.learning.clips` chooses them)."""

    BEST = "best"
    WORST = "worst"
    PAIR = "pair"
    """BC and DAgger side by side on one seed."""
    CRASH = "crash"
    """A thumbnail of the terminal world of a collision."""


class ClipFrames(enum.StrEnum):
    """What a clip's frames between two decisions are (:mod:`drive_il.recording.animation`)."""

    SIMULATED = "simulated"
    """One per physics step, the simulator's logged world after it (``/drive_il/substep_world``)."""
    INTERPOLATED = "interpolated"
    """Blends of the two decision worlds around them (logs without sub-steps; folders from before them)."""


@dataclass(frozen=True)
class Clip:
    """One picture of the report's episodes, listed in ``run.json``'s ``clips``.

    Attributes:
        path: the GIF or PNG, relative to the run folder.
        kind: what it shows.
        policies: who drove (two for a pair: BC first).
        seed: the evaluation seed.
        collided: per policy, whether that episode ended in a collision.
        progress_m: per policy, the episode's progress [m].
        logs: the MCAP files it was drawn from, one per policy, relative to the run folder.
        frames: what its frames between decisions are; a folder from before sub-steps were logged
            has interpolated ones.
    """

    path: str
    kind: ClipKind
    policies: tuple[str, ...]
    seed: int
    collided: tuple[bool, ...]
    progress_m: tuple[float, ...]
    logs: tuple[str, ...] = ()
    frames: ClipFrames = ClipFrames.INTERPOLATED


@dataclass(frozen=True)
class RunMeta:
    """``run.json``: what ran, and (since the manifest) which files the report may read."""

    scenario: str
    scenario_hash: str = ""
    action_space: str = ""
    sensor: str = ""
    eval_seeds: tuple[int, ...] = ()
    label_budgets: tuple[int, ...] = ()
    wall_time_s: float = math.nan
    command: str = ""
    commit: str = ""
    version: str = ""
    """drive-il's version that wrote the folder (empty in folders written before it was recorded)."""
    evaluations: tuple[str, ...] | None = None
    animations: tuple[str, ...] = ()
    clips: tuple[Clip, ...] = ()
    realizability: tuple[HeldOutAgreement, ...] = ()


@dataclass(frozen=True)
class HeldOutAgreement:
    """A BC student's agreement with the expert on the held-out expert states (the realizability gap's data)."""

    policy: str
    labels: int
    agreement_on_expert: float
    holdout_states: int | None = None


@dataclass(frozen=True)
class Episode:
    """One evaluation episode (a row of ``eval/<policy>.json``); error episodes have NaN measures."""

    seed: int
    collided: bool
    offroad: bool = False
    mean_speed_mps: float = math.nan
    progress_m: float = math.nan
    episode_return: float = math.nan
    min_ttc_s: float = math.nan
    steps: int = 0
    error: str = ""


@dataclass(frozen=True)
class Intervals:
    """95% intervals of a policy's table metrics: Wilson for the collision rate, bootstrap otherwise."""

    collision_rate: tuple[float, float]
    mean_speed_mps: tuple[float, float]
    progress_m: tuple[float, float]
    mean_return: tuple[float, float]
    min_ttc_s: tuple[float, float]


@dataclass(frozen=True)
class PolicyResult:
    """One policy's evaluation: its :class:`Summary`, its episodes and the intervals over them."""

    name: str
    labels: int | None
    summary: Summary
    episodes: tuple[Episode, ...]
    ci95: Intervals
    networks: int | None = None
    """A student's network count (an ensemble's members); None for the expert, the autopilot and folders
    written before it was recorded."""

    @property
    def driven(self) -> tuple[Episode, ...]:
        """The episodes driven to an end: error episodes are in no interval and no pairing."""
        return tuple(e for e in self.episodes if not e.error)

    @property
    def collided_by_seed(self) -> dict[int, bool]:
        """Per evaluation seed, whether the episode ended in a collision (for paired comparisons)."""
        return {e.seed: e.collided for e in self.driven}

    def speed_by_seed(self) -> dict[int, float]:
        return {e.seed: e.mean_speed_mps for e in self.driven}

    def progress_by_seed(self) -> dict[int, float]:
        return {e.seed: e.progress_m for e in self.driven}


@dataclass(frozen=True)
class Curves:
    """A trained student's per-epoch curves (``curves.json``); losses in nats per label."""

    train_loss: tuple[float, ...]
    val_loss: tuple[float, ...]


@dataclass(frozen=True)
class Round:
    """One DAgger round of ``rounds.json`` (round 0: the expert's demonstrations and BC on them).

    Counts added later (takeovers by trigger, driven minutes, steps, held-out states) are None in
    older folders; the report then shows the rate without its interval.
    """

    round: int
    beta: float
    labels: int | None = None
    episodes: int | None = None
    takeovers_per_min: float = math.nan
    expert_share: float = math.nan
    agreement_on_own: float = math.nan
    agreement_on_expert: float = math.nan
    val_loss: float = math.nan
    train_samples: int | None = None
    collisions: int | None = None
    errors: int = 0
    takeovers: int | None = None
    takeovers_predicted_collision: int | None = None
    takeovers_low_ttc: int | None = None
    takeovers_disagreement_in_risk: int | None = None
    driven_min: float = math.nan
    steps: int | None = None
    holdout_states: int | None = None
    visited_states: int | None = None
    expert_labels: int | None = None
    """The round's own labels (``labels`` is the running total); fewer than ``visited_states`` with a query rule."""
    expert_s: float = math.nan
    """The round's decision seconds, the expert's calls nearly all of it [s]."""
    curves: Curves | None = None

    @property
    def own_states_judged(self) -> int | None:
        """n of ``agreement_on_own``: the states the expert labelled (all of them without a query rule;
        folders written before ``expert_labels`` was recorded give every step)."""
        return self.expert_labels if self.expert_labels is not None else self.steps

    @property
    def driven_episodes(self) -> int | None:
        return None if self.episodes is None else self.episodes - self.errors


@dataclass(frozen=True)
class Timing:
    decision_ms_mean: float
    decision_ms_p95: float
    decisions: int | None = None


@dataclass(frozen=True)
class DecisionTime:
    """``decision_time.json``: decision times measured alone, serially, on ``seeds``."""

    policies: dict[str, Timing]
    method: str = ""
    seeds: tuple[int, ...] = ()


@dataclass(frozen=True)
class Run:
    meta: RunMeta
    policies: dict[str, PolicyResult]  # report order: expert, autopilot, bc_N by N, dagger rounds by K
    rounds: tuple[Round, ...] = ()
    gifs: dict[str, bytes] = field(default_factory=dict)  # "<policy>_best" / "<policy>_worst" -> GIF
    decision_time: DecisionTime | None = None  # None in folders written before it
    clips: tuple[tuple[Clip, bytes], ...] = ()  # run.json's clips with their files' bytes, in its order

    def bc_by_labels(self) -> dict[int, PolicyResult]:
        return {int(m[1]): p for n, p in self.policies.items() if (m := _BC.fullmatch(n))}

    def dagger_rounds(self) -> list[tuple[int, int | None, PolicyResult]]:
        """(round, cumulative labels, policy), by round."""
        return sorted(
            ((int(m[1]), p.labels, p) for n, p in self.policies.items() if (m := _DAGGER.fullmatch(n))),
            key=lambda r: r[0],
        )

    @property
    def bc(self) -> PolicyResult | None:
        bcs = self.bc_by_labels()
        return bcs[max(bcs)] if bcs else None

    @property
    def dagger(self) -> PolicyResult | None:
        return self.dagger_rounds()[-1][2] if self.dagger_rounds() else None

    def shared_seeds(self, names: list[str] | None = None) -> list[int]:
        """The seeds every named policy (default: every policy) drove to an end, sorted."""
        chosen = [self.policies[n] for n in names] if names else list(self.policies.values())
        sets = [set(p.collided_by_seed) for p in chosen]
        return sorted(set.intersection(*sets)) if sets else []


def _order(name: str) -> tuple:
    for rank, pattern in ((2, _BC), (3, _DAGGER)):
        if m := pattern.fullmatch(name):
            return (rank, int(m[1]), name)
    return ({"expert": 0, EXPERT_ON_SENSOR: 1, "autopilot": 1}.get(name, 4), 0, name)


def _listed(run_dir: Path, meta: RunMeta) -> tuple[list[Path], list[Path]]:
    """The evaluation files and animations the manifest (``run.json``) lists, in report order.

    Nothing else in the folder is read: a leftover ``eval/dagger_round_7.json`` of an earlier job
    must not become this run's final result. Folders written before the manifest listed its files
    fall back to every ``eval/*.json`` and ``eval/*.gif``.
    """
    if meta.evaluations is None:
        return (
            sorted((run_dir / "eval").glob("*.json"), key=lambda f: _order(f.stem)),
            sorted((run_dir / "eval").glob("*.gif"), key=lambda f: f.stem),
        )
    for name in (*meta.evaluations, *meta.animations, *(c.path for c in meta.clips)):
        if Path(name).is_absolute() or ".." in Path(name).parts:
            raise RunFolderError(
                f"{run_dir / 'run.json'}: {name}: listed files must lie inside the run folder"
            )
    evaluations = sorted((run_dir / p for p in meta.evaluations), key=lambda f: _order(f.stem))
    return evaluations, sorted((run_dir / p for p in meta.animations), key=lambda f: f.stem)


def _summary(doc: dict, where: str) -> Summary:
    """The eval file's summary; ``errors`` of older folders comes from their error rate."""
    if isinstance(doc, dict) and "errors" not in doc and isinstance(doc.get("error_rate"), int | float):
        doc = doc | {"errors": round(doc["error_rate"] * doc.get("episodes", 0))}
    return parse(Summary, doc, where)


def _policy(file: Path, round_labels: dict[str, int | None]) -> PolicyResult:
    doc = read_json(file)
    if not isinstance(doc, dict) or not isinstance(doc.get("summary"), dict):
        raise RunFolderError(f"{file}: not a policy evaluation (no 'summary' object)")
    rows = doc.get("episodes") or []
    if not isinstance(rows, list):
        raise RunFolderError(f"{file}: episodes: expected a list")
    episodes = tuple(parse(Episode, e, f"{file}: episodes[{i}]", renamed={"return": "episode_return"})
                     for i, e in enumerate(rows))  # fmt: skip
    name = doc.get("policy") or file.stem
    labels = doc.get("labels")
    if labels is None:  # a student's budget is implied by its name (BC) or its round (DAgger)
        labels = int(m[1]) if (m := _BC.fullmatch(name)) else round_labels.get(name)
    driven = [e for e in rows if isinstance(e, dict) and not e.get("error")]
    boot = episode_ci95(driven, rng=np.random.default_rng(0))
    collisions = sum(bool(e["collided"]) for e in driven)
    ci = Intervals(wilson_interval(collisions, len(driven)), boot["mean_speed_mps"], boot["progress_m"],
                   boot["mean_return"], boot["min_ttc_s"])  # fmt: skip
    networks = doc.get("networks")
    if networks is not None and (isinstance(networks, bool) or not isinstance(networks, int) or networks < 1):
        raise RunFolderError(f"{file}: networks: expected a positive integer, got {networks!r}")
    summary = _summary(doc["summary"], f"{file}: summary")
    return PolicyResult(str(name), labels, summary, episodes, ci, networks=networks)


def load_evaluation(file: Path) -> PolicyResult:
    """One ``eval/<policy>.json`` as the main job writes it (``labels`` as recorded in it)."""
    return _policy(Path(file), {})


def read_rounds(run_dir: Path) -> tuple[Round, ...]:
    """``rounds.json`` with each round's ``policy_K/curves.json``; () when the folder has no rounds."""
    file = run_dir / "rounds.json"
    if not file.exists():
        return ()
    doc = read_json(file)
    if not isinstance(doc, list) or not all(isinstance(r, dict) and "round" in r for r in doc):
        raise RunFolderError(f"{file}: expected a list of round objects, each with a 'round'")
    rounds = []
    for i, r in enumerate(doc):
        row = parse(Round, {k: v for k, v in r.items() if k != "curves"}, f"{file}: [{i}]")
        curves_file = run_dir / f"policy_{row.round}" / "curves.json"
        if curves_file.exists():
            row = replace(row, curves=parse(Curves, read_json(curves_file), str(curves_file)))
        rounds.append(row)
    return tuple(sorted(rounds, key=lambda r: r.round))


def load_run(run_dir: Path) -> Run:
    """Read a run folder; bootstrap intervals use ``default_rng(0)`` per policy, so they are reproducible."""
    run_dir = Path(run_dir)
    meta = parse(RunMeta, read_json(run_dir / "run.json"), str(run_dir / "run.json"))
    evaluations, animations = _listed(run_dir, meta)
    if not evaluations:
        raise RunFolderError(f"{run_dir / 'eval'}: no policy evaluations (eval/<policy>.json)")
    rounds = read_rounds(run_dir)
    round_labels = {f"dagger_round_{r.round}": r.labels for r in rounds}
    policies = {p.name: p for p in (_policy(f, round_labels) for f in evaluations)}
    try:
        gifs = {f.stem: f.read_bytes() for f in animations}
        clips = tuple((c, (run_dir / c.path).read_bytes()) for c in meta.clips)
    except OSError as exc:
        raise RunFolderError(
            f"{exc.filename}: listed in run.json but cannot be read: {exc.strerror}"
        ) from None
    timing_file = run_dir / "decision_time.json"
    timing = None
    if timing_file.exists():
        doc = read_json(timing_file)
        if not (isinstance(doc, dict) and isinstance(doc.get("policies"), dict)):
            raise RunFolderError(f"{timing_file}: expected an object with a 'policies' object")
        timing = parse(DecisionTime, doc, str(timing_file))
    return Run(meta, policies, rounds, gifs, timing, clips)


def load_dagger_folder(folder: Path) -> Run:
    """A ``drive-il dagger`` folder (``rounds.json`` and ``policy_K/``, no evaluations): its rounds only."""
    return Run(RunMeta(scenario=Path(folder).name), {}, read_rounds(Path(folder)))
