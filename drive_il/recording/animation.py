"""Episode animations from MCAP logs: the logged worlds, in between at the simulation rate, and who drove.

A log holds one world per *decision* (``/drive_il/world``; 1 Hz on ``highway``) while the simulator
steps ``simulation_hz / decision_hz`` times in between. Animations play at the simulation rate:

- from a log recorded with sub-steps (``/drive_il/substep_world``, the report's clip logs), one
  frame per **physics step**, each the simulator's own world after that step (:data:`SUBSTEP_NOTE`);
- from any other log, by **interpolating** between consecutive logged worlds: positions, speeds and
  headings linearly (headings the short way round), vehicles matched by id. Those in-between frames
  approximate the simulated sub-steps (a lane change or a crash inside a decision becomes a straight
  blend), and captions say so (:data:`INTERPOLATION_NOTE`).

Every logged world is shown exactly either way. Drawing is in :mod:`.drawing`.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drive_il.recording import codec
from drive_il.recording.reader import EpisodeEntry, LogError, episodes, iter_messages
from drive_il.recording.replay import scenario_of
from drive_il.recording.writer import Topic
from drive_il.sim.actions import ContinuousAction, MetaAction
from drive_il.sim.geometry import wrap_angle
from drive_il.sim.world import Lane, World

INTERPOLATION_NOTE = (
    "Frames play at the simulation rate; between two logged decisions (one world each) positions, speeds "
    "and headings are interpolated linearly, so in-between frames approximate the simulated sub-steps."
)
SUBSTEP_NOTE = (
    "Frames play at the simulation rate, one per physics step: each is the simulator's world after that "
    "step, as logged (/drive_il/substep_world), not an interpolation between decisions."
)


def frames_note(simulated: bool) -> str:
    """What a caption says about the frames between two decisions."""
    return SUBSTEP_NOTE if simulated else INTERPOLATION_NOTE


@dataclass(frozen=True, eq=False)
class Track:
    """One logged episode as an animation needs it.

    Attributes:
        seed, policy: the episode's seed and the policy that drove it.
        collided: the episode ended in a collision of the ego.
        worlds: the logged worlds, one per decision step and the terminal one (``steps + 1``).
        actions: the executed action's name per decision step (``steps``).
        drivers: who drove each decision step (``student``, ``expert``, ``native``...).
        reasons: why the expert took over at that step; empty when it did not.
        substeps: physics steps per decision, ``simulation_hz / decision_hz``.
        between: per decision step, the logged worlds after each of its physics steps but the last
            (``/drive_il/substep_world``); empty when the log has none (frames are interpolated then).
    """

    seed: int
    policy: str
    collided: bool
    worlds: tuple[World, ...]
    actions: tuple[str, ...]
    drivers: tuple[str, ...]
    reasons: tuple[str, ...]
    substeps: int
    between: tuple[tuple[World, ...], ...] = ()

    @property
    def lanes(self) -> tuple[Lane, ...]:
        return self.worlds[0].lanes

    @property
    def simulated(self) -> bool:
        """Every frame is a logged world: the log has the physics steps between decisions, or there are
        none (one physics step per decision: ``lane-keeping``, ``highway-continuous``)."""
        return bool(self.between) or self.substeps == 1

    def fractions(self, k: int) -> list[float]:
        """Where each frame of decision step ``k`` lies between its two worlds, 0 (its own) first, below 1.

        One per logged physics step, by simulation time; else ``substeps`` evenly spaced.
        """
        if not self.between:
            return [j / self.substeps for j in range(self.substeps)]
        t0, t1 = self.worlds[k].time_s, self.worlds[k + 1].time_s
        return [0.0, *((w.time_s - t0) / (t1 - t0) for w in self.between[k])]

    @property
    def decision_dt_s(self) -> float:
        return float(self.worlds[1].time_s - self.worlds[0].time_s) if len(self.worlds) > 1 else 1.0


@dataclass(frozen=True, eq=False)
class Pose:
    """Where every vehicle is in one frame; row 0 is the ego. Arrays ``(N,)`` unless noted.

    Attributes:
        position_m: ``(N, 2)`` centres in the world frame [m].
        heading_rad, length_m, width_m: [rad], [m], [m].
        crashed: drawn as crashed.
        time_s: simulation time of the frame [s].
        ego_speed_mps: the ego's speed [m/s].
        step: the decision step whose action, driver and reason the frame shows.
        final: the terminal frame (the crash marker goes here).
    """

    position_m: np.ndarray
    heading_rad: np.ndarray
    length_m: np.ndarray
    width_m: np.ndarray
    crashed: np.ndarray
    time_s: float
    ego_speed_mps: float
    step: int
    final: bool = False


def action_name(action: MetaAction | ContinuousAction) -> str:
    """``FASTER`` for a meta-action, ``a +1.2 m/s2, steer -0.03 rad`` for a continuous one."""
    if isinstance(action, MetaAction):
        return action.name
    return f"a {action.acceleration_mps2:+.1f} m/s2, steer {action.steering_rad:+.2f} rad"


def read_track(path: str | Path, *, seed: int) -> Track:
    """The first complete episode of ``seed`` in the log at ``path``; a :class:`LogError` when there is none."""
    return read_tracks(path, [seed])[int(seed)]


def read_tracks(path: str | Path, seeds: Iterable[int]) -> dict[int, Track]:
    """The first complete episode of each of ``seeds`` in the log at ``path``, in one pass over the file.

    One pass, not one per episode: the report draws every crash of a policy from one log.
    """
    path = Path(path)
    wanted = {int(s) for s in seeds}
    entries: dict[int, EpisodeEntry] = {}
    for e in episodes(path):
        if int(e.start.seed) in wanted:
            entries.setdefault(int(e.start.seed), e)
    if missing := sorted(wanted - set(entries)):
        raise LogError(path, f"no complete episode with seed {', '.join(map(str, missing))}")
    scenario = scenario_of(path)
    road, sumo = scenario.road, scenario.sumo
    substeps = road.simulation_hz // road.decision_hz if road is not None else sumo.steps_per_decision
    numbers = {e.start.episode: seed for seed, e in entries.items()}
    lanes: dict[int, tuple[Lane, ...]] = {}
    parts: dict[int, tuple[list, list, list, list, list]] = {n: ([], [], [], [], []) for n in numbers}
    topics = [Topic.ROAD, Topic.WORLD, Topic.SUBSTEP_WORLD, Topic.EXECUTED_ACTION, Topic.CONTROL]
    for topic, _, message in iter_messages(path, topics):
        if message.episode not in numbers:
            continue
        worlds, actions, drivers, reasons, inside = parts[message.episode]
        if topic == Topic.ROAD:
            lanes[message.episode] = codec.lanes_from_message(message)
        elif topic in (Topic.WORLD, Topic.SUBSTEP_WORLD):
            world = codec.world_from_message(message, lanes.get(message.episode, ()))
            (worlds if topic == Topic.WORLD else inside).append(world)
        elif topic == Topic.EXECUTED_ACTION:
            actions.append(action_name(codec.action_from_message(message)))
        else:
            drivers.append(message.driver)
            reasons.append(message.reason if message.driver == "expert" else "")
    return {
        seed: Track(seed=seed, policy=str(entries[seed].start.policy), collided=bool(entries[seed].end.collided),
                    worlds=tuple(parts[n][0]), actions=tuple(parts[n][1]), drivers=tuple(parts[n][2]),
                    reasons=tuple(parts[n][3]), substeps=max(1, substeps),
                    between=by_decision(parts[n][4], len(parts[n][1])))
        for n, seed in numbers.items()
    }  # fmt: skip


def by_decision(inside: list[World], steps: int) -> tuple[tuple[World, ...], ...]:
    """Sub-step worlds grouped by their decision step (``World.step``), ``steps`` groups; none: ``()``."""
    if not inside:
        return ()
    groups: list[list[World]] = [[] for _ in range(steps)]
    for world in inside:
        groups[world.step].append(world)
    return tuple(tuple(g) for g in groups)


def blend(a: np.ndarray, b: np.ndarray, alpha: float) -> np.ndarray:
    """``(1 - alpha) a + alpha b``, elementwise."""
    return (1.0 - alpha) * a + alpha * b


def blend_angle(a_rad: np.ndarray, b_rad: np.ndarray, alpha: float) -> np.ndarray:
    """Angles interpolated the short way round [rad]: from pi - 0.1 to -pi + 0.1 passes through pi."""
    return a_rad + alpha * wrap_angle(b_rad - a_rad)


def pose_between(before: World, after: World, alpha: float, *, step: int) -> Pose:
    """The frame ``alpha`` (0..1) of the way from ``before`` to ``after``.

    A vehicle in both worlds (matched by id) moves in between; one in ``before`` only is shown where
    it was (it leaves the scene at the next logged world), one in ``after`` only appears there.
    """
    v, w = before.vehicles, after.vehicles
    rows = {int(i): r for r, i in enumerate(w.id)}
    match = np.array([rows.get(int(i), -1) for i in v.id])
    both = match >= 0
    position = v.position_m.copy()
    heading = v.heading_rad.copy()
    speed = v.speed_mps.copy()
    position[both] = blend(v.position_m[both], w.position_m[match[both]], alpha)
    heading[both] = blend_angle(v.heading_rad[both], w.heading_rad[match[both]], alpha)
    speed[both] = blend(v.speed_mps[both], w.speed_mps[match[both]], alpha)
    return Pose(
        position_m=position,
        heading_rad=heading,
        length_m=v.length_m,
        width_m=v.width_m,
        crashed=v.crashed.copy(),
        time_s=float(blend(np.float64(before.time_s), np.float64(after.time_s), alpha)),
        ego_speed_mps=float(speed[0]),
        step=step,
    )


def pose_at(world: World, *, step: int, final: bool = False) -> Pose:
    """A logged world as it is."""
    v = world.vehicles
    return Pose(v.position_m, v.heading_rad, v.length_m, v.width_m, v.crashed, float(world.time_s),
                float(v.speed_mps[0]), step, final)  # fmt: skip


def poses(track: Track) -> Iterator[Pose]:
    """Every frame of the episode at the simulation rate, then the terminal world: per decision step its
    world and, in order, its logged physics steps (:attr:`Track.between`) or ``substeps - 1`` blends."""
    last = len(track.worlds) - 1
    for k in range(last):
        yield pose_at(track.worlds[k], step=k)
        if track.between:
            yield from (pose_at(world, step=k) for world in track.between[k])
        else:
            for j in range(1, track.substeps):
                yield pose_between(track.worlds[k], track.worlds[k + 1], j / track.substeps, step=k)
    yield pose_at(track.worlds[last], step=max(last - 1, 0), final=True)
