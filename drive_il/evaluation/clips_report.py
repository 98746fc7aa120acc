"""The report's episode sections: best and worst, BC and DAgger on one seed, every crash.

The pictures are ``run.json``'s ``clips`` (:class:`~.run_folder.Clip`), drawn from MCAP logs by
:mod:`drive_il.learning.clips`, whose rules the text quotes so that "best" and "worst" mean
something on the page. Older folders with bare ``animations`` keep their one section.
"""

from __future__ import annotations

from drive_il.evaluation.html import Figure, Section, data_uri, gif
from drive_il.evaluation.run_folder import Clip, ClipFrames, ClipKind, Run
from drive_il.learning.clips import BEST_RULE, PAIR_RULE, WORST_RULE
from drive_il.recording.animation import frames_note
from drive_il.recording.drawing import HOLD_S

LEGEND = (
    "Overlay: simulation time, the ego's speed, the executed action and who drives; the ego is green while "
    "the student drives and orange while the expert does, the road is shaded orange during an expert "
    "takeover (evaluation episodes have none), and a collision's last frame carries a red cross and CRASH, "
    f"held for {HOLD_S:g} s. The camera follows the ego along the road and never sideways. The logs the pictures are drawn "
    "from open in Foxglove with foxglove/drive_il.json (README: Opening a log in Foxglove)."
)


def _uri(clip: Clip, data: bytes) -> str:
    return data_uri(data, "gif" if clip.path.lower().endswith(".gif") else "png")


def _outcome(clip: Clip, row: int) -> str:
    return f"{'collision' if clip.collided[row] else 'no collision'}, {clip.progress_m[row]:.0f} m"


FRAME_WORDS = {
    ClipFrames.SIMULATED: "one frame per physics step",
    ClipFrames.INTERPOLATED: "frames interpolated between decisions",
}


def caption(clip: Clip) -> str:
    """``dagger_round_6, best: seed 100012, no collision, 812 m (one frame per physics step)``; a pair
    names both outcomes; a crash thumbnail (one world) says nothing about frames."""
    frames = f" ({FRAME_WORDS[clip.frames]})"
    if clip.kind is ClipKind.PAIR:
        both = "; ".join(f"{p} {_outcome(clip, i)}" for i, p in enumerate(clip.policies))
        return f"seed {clip.seed}: top {clip.policies[0]}, bottom {clip.policies[1]} ({both}){frames}"
    name = clip.policies[0]
    if clip.kind is ClipKind.CRASH:
        return f"{name}: seed {clip.seed}, {_outcome(clip, 0)}"
    return f"{name}, {clip.kind.value}: seed {clip.seed}, {_outcome(clip, 0)}{frames}"


def _frames_text(clips: list[tuple[Clip, bytes]]) -> str:
    """What the animations' in-between frames are: logged physics steps, or interpolations (older folders)."""
    simulated = [c.frames is ClipFrames.SIMULATED for c, _ in clips]
    if all(simulated) or not any(simulated):
        return frames_note(all(simulated))
    which = ", ".join(c.path for c, _ in clips if c.frames is ClipFrames.SIMULATED)
    return f"{frames_note(True)} That holds for {which} only. {frames_note(False)}"


def _drawn_from(clips: list[tuple[Clip, bytes]]) -> str:
    logs = sorted({log for c, _ in clips for log in c.logs})
    return f"Drawn from {', '.join(logs)} in the run folder." if logs else ""


def _section(
    title: str,
    clips: list[tuple[Clip, bytes]],
    text: tuple[str, ...],
    *,
    thumb: bool = False,
    empty: str = "",
) -> Section:
    """A section of clips: the text and where they were drawn from; captions on the page, a list in markdown."""
    drawn = _drawn_from(clips)
    figures = tuple(Figure(_uri(c, d), caption(c), caption(c), thumb=thumb) for c, d in clips)
    return Section(title, text + ((drawn,) if drawn else ()), bullets=tuple(caption(c) for c, _ in clips),
                   figures=figures, empty=empty, bullets_in_html=False)  # fmt: skip


def _of(run: Run, *kinds: ClipKind) -> list[tuple[Clip, bytes]]:
    return [(c, data) for c, data in run.clips if c.kind in kinds]


def clip_sections(run: Run) -> list[Section]:
    """The episode sections of a run; an older folder's bare GIFs get the one ``Episodes`` section."""
    if not run.clips:
        if not run.gifs:
            return []
        figures = tuple(gif(data, stem) for stem, data in run.gifs.items())
        return [Section("Episodes", figures=figures, in_markdown=False)]
    extremes, pairs = _of(run, ClipKind.BEST, ClipKind.WORST), _of(run, ClipKind.PAIR)
    crashes = _of(run, ClipKind.CRASH)
    policies = ", ".join(p.name for p in (run.policies.get("expert"), run.bc, run.dagger) if p is not None)
    sections = []
    if extremes:
        who = extremes[0][0].policies[0]
        sections.append(_section("Episodes", extremes, (
            f"The final DAgger student ({who}) on its evaluation seeds. Best and worst are defined: {BEST_RULE}; "
            f"{WORST_RULE}.", _frames_text(extremes), LEGEND)))  # fmt: skip
    if pairs:
        sections.append(_section("BC and DAgger on the same seed", pairs, (
            f"The seed is chosen by a fixed rule: {PAIR_RULE}. Both panels run on one clock; the one that ends "
            "first holds its last frame.", _frames_text(pairs))))  # fmt: skip
    sections.append(_section("Crashes", crashes, (
        f"Every collision of the final policies' evaluation ({policies}): {len(crashes)}, each the terminal world "
        "of the episode (the red cross marks the ego), with its policy and seed.",),
        thumb=True, empty=f"No collisions in the final evaluation of {policies}."))  # fmt: skip
    return sections
