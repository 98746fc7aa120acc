"""The report's episode clips: which evaluation episodes it shows, recorded to MCAP, drawn from the logs.

The final evaluations (:func:`drive_il.learning.pipeline.evaluate`) drive without logging. The
episodes the report shows are driven again, with the same policy on the same seed (an episode
depends on its seed alone, and :func:`record_clips` checks that each one ends as in the
evaluation), into ``eval/clips_<policy>*.mcap`` with the Foxglove scene (the animated ones with every
physics step's world, see :func:`record_clips`), and every picture is drawn from those logs
(:mod:`drive_il.recording.clip_files`). Which episodes (each rule a pure function):

- **best** and **worst** of the final DAgger student (:func:`best_and_worst`);
- **BC and DAgger on one seed** (:func:`pair_seed`);
- **every crash** of the final policies' evaluation (:func:`crash_seeds`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from drive_il.config import Scenario
from drive_il.evaluation.run_folder import Clip, ClipFrames, ClipKind, Episode
from drive_il.jobs import files
from drive_il.policies.registry import PolicyFactory
from drive_il.recording.animation import Track, read_tracks
from drive_il.recording.clip_files import episode_gif, last_frame_png, side_by_side_gif
from drive_il.rollout.collection import record_episodes
from drive_il.rollout.executors import Executor

BEST_RULE = "best: of the episodes without a collision, the one with the most progress (ties: the lower seed)"
WORST_RULE = (
    "worst: of the episodes with a collision, the one with the least progress; without any collision, "
    "the episode with the least progress (ties: the lower seed)"
)
PAIR_RULE = (
    "the first evaluation seed (in seed order) on which exactly one of the two collided; if there is "
    "none, the shared seed on which their progress differs most"
)


def _driven(rows: Sequence[Episode]) -> list[Episode]:
    """Episodes driven to an end (an error episode has no picture)."""
    return sorted((e for e in rows if not e.error), key=lambda e: e.seed)


def best_and_worst(rows: Sequence[Episode]) -> tuple[Episode, Episode] | None:
    """The best and worst episodes by :data:`BEST_RULE` and :data:`WORST_RULE`; None without any."""
    driven = _driven(rows)
    if not driven:
        return None
    safe = [e for e in driven if not e.collided]
    crashed = [e for e in driven if e.collided]
    best = max(safe or driven, key=lambda e: (e.progress_m, -e.seed))
    worst = min(crashed or driven, key=lambda e: (e.progress_m, e.seed))
    return best, worst


def pair_seed(bc: Sequence[Episode], dagger: Sequence[Episode]) -> int | None:
    """The seed on which BC and DAgger are shown side by side, by :data:`PAIR_RULE`; None when none is shared."""
    mine = {e.seed: e for e in _driven(bc)}
    theirs = {e.seed: e for e in _driven(dagger)}
    shared = sorted(set(mine) & set(theirs))
    for seed in shared:
        if mine[seed].collided != theirs[seed].collided:
            return seed
    if not shared:
        return None
    return max(shared, key=lambda s: (abs(mine[s].progress_m - theirs[s].progress_m), -s))


def crash_seeds(rows: Sequence[Episode]) -> list[int]:
    """Every collision's seed, in seed order."""
    return [e.seed for e in _driven(rows) if e.collided]


@dataclass(frozen=True)
class Wanted:
    """A policy whose episodes the report shows: its name, factory and final evaluation rows."""

    name: str
    factory: PolicyFactory
    rows: tuple[Episode, ...]


def choose(final: Wanted, bc: Wanted | None, others: Sequence[Wanted]) -> list[Clip]:
    """The clips to make, paths relative to the run folder: best, worst, the pair, then every crash.

    ``final`` is the final DAgger student, ``bc`` the final BC, ``others`` the rest of the final
    policies (the expert) whose crashes the gallery shows too.
    """

    def clip(kind: ClipKind, path: str, episodes: Sequence[Episode]) -> Clip:
        return Clip(path=path, kind=kind, policies=tuple(p for p, _ in episodes), seed=episodes[0][1].seed,
                    collided=tuple(e.collided for _, e in episodes),
                    progress_m=tuple(e.progress_m for _, e in episodes))  # fmt: skip

    out = []
    extremes = best_and_worst(final.rows)
    if extremes is not None:
        for kind, episode in zip((ClipKind.BEST, ClipKind.WORST), extremes, strict=True):
            out.append(clip(kind, f"eval/{final.name}_{kind.value}.gif", [(final.name, episode)]))
    seed = pair_seed(bc.rows, final.rows) if bc is not None else None
    if seed is not None:
        pair = [(bc.name, _at(bc.rows, seed)), (final.name, _at(final.rows, seed))]
        out.append(clip(ClipKind.PAIR, f"eval/{bc.name}_vs_{final.name}_seed{seed}.gif", pair))
    for w in [final, *([bc] if bc is not None else []), *others]:
        for s in crash_seeds(w.rows):
            out.append(clip(ClipKind.CRASH, f"eval/crash_{w.name}_seed{s}.png", [(w.name, _at(w.rows, s))]))
    return out


def _at(rows: Sequence[Episode], seed: int) -> Episode:
    return next(e for e in rows if e.seed == seed)


def _drive_again(
    scenario: Scenario, wanted: Wanted, seeds: list[int], stem: Path, executor: Executor, *, substeps: bool
) -> dict[int, tuple[Track, Path]]:
    """``seeds`` driven by ``wanted`` into logs at ``stem``; per seed its track and log.

    An episode that ends otherwise than in the evaluation is a bug (determinism lost), raised as a
    ``RuntimeError``.
    """
    chunks = record_episodes(scenario, wanted.factory, seeds, stem, executor=executor, scene=True, label=False,
                             substeps=substeps)  # fmt: skip
    out = {}
    for chunk in chunks:
        for record in chunk.records:
            expected = _at(wanted.rows, record.seed)
            if record.collided != expected.collided or record.steps != expected.steps:
                raise RuntimeError(f"{wanted.name} on seed {record.seed} ended otherwise than in its evaluation "
                                   f"(collided {record.collided}, {record.steps} steps): not deterministic")  # fmt: skip
        read = read_tracks(chunk.path, [r.seed for r in chunk.records])
        out |= {seed: (track, chunk.path) for seed, track in read.items()}
    return out


def record_clips(
    scenario: Scenario, run_dir: Path, clips: list[Clip], policies: Sequence[Wanted], executor: Executor
) -> list[Clip]:
    """Drive every clip's episodes again, draw each picture from the logs; returns the clips with their ``logs``.

    The animated episodes go to ``eval/clips_<policy>*.mcap`` with every physics step's world
    (``/drive_il/substep_world``: one frame per physics step); the episodes that are only a crash
    thumbnail (the terminal world) to ``eval/clips_<policy>_stills*.mcap`` without them, which
    would cost a world per physics step for pictures that show none.
    """
    by_name = {w.name: w for w in policies}
    tracks: dict[tuple[str, int], Track] = {}
    logs: dict[tuple[str, int], Path] = {}
    for name in dict.fromkeys(p for c in clips for p in c.policies):
        mine = [c for c in clips if name in c.policies]
        animated = sorted({c.seed for c in mine if c.kind is not ClipKind.CRASH})
        stills = sorted({c.seed for c in mine} - set(animated))
        for stem, seeds, substeps in (
            (f"clips_{name}", animated, True),
            (f"clips_{name}_stills", stills, False),
        ):
            if seeds:
                drawn = _drive_again(scenario, by_name[name], seeds, run_dir / "eval" / f"{stem}.mcap",
                                     executor, substeps=substeps)  # fmt: skip
                tracks |= {(name, seed): track for seed, (track, _) in drawn.items()}
                logs |= {(name, seed): path for seed, (_, path) in drawn.items()}
    out = []
    for c in clips:
        drawn = [tracks[(p, c.seed)] for p in c.policies]
        if c.kind is ClipKind.CRASH:
            data = last_frame_png(drawn[0], label=f"{c.policies[0]} seed {c.seed}")
        elif c.kind is ClipKind.PAIR:
            data = side_by_side_gif(drawn, list(c.policies))
        else:
            data = episode_gif(drawn[0], label=f"{c.policies[0]} seed {c.seed}")
        files.write_bytes(run_dir / c.path, data)
        used = tuple(logs[(p, c.seed)].relative_to(run_dir).as_posix() for p in c.policies)
        simulated = all(t.simulated for t in drawn)
        frames = ClipFrames.SIMULATED if simulated else ClipFrames.INTERPOLATED
        out.append(Clip(c.path, c.kind, c.policies, c.seed, c.collided, c.progress_m, used, frames))
    return out
