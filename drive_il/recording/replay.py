"""Re-simulate a logged episode from its seed and executed actions; compare it with the log.

A log is reproducible when the re-simulated privileged world equals the logged one
at every step, bit for bit: the backend is deterministic given the seed and the
actions, and the log stores both. A log with the physics steps' worlds
(``/drive_il/substep_world``) is checked at every physics step too.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from pydantic import ValidationError

from drive_il.config import Engine, Scenario
from drive_il.recording import codec, sumo_inputs
from drive_il.recording.reader import LogError, episodes, iter_messages, read_metadata
from drive_il.recording.writer import Topic
from drive_il.sim.backend import EgoDriver
from drive_il.sim.factory import make_backend


@dataclass(frozen=True)
class ReplayResult:
    episode: int
    seed: int
    steps: int
    divergence: tuple[int, str] | None
    """``(step, field)`` of the first difference, when verifying found one (``physics step j: field``
    for a logged physics step inside decision ``step``)."""
    video: Path | None


def scenario_of(path: Path) -> Scenario:
    """The scenario a log was recorded with; a SUMO one reads the files the log carries (:mod:`.sumo_inputs`)."""
    meta = read_metadata(path)
    config = meta.scenario_config
    sumo = isinstance(config, dict) and isinstance(config.get("sumo"), dict)
    try:
        if sumo:
            inputs = meta.sumo_inputs
            config = sumo_inputs.own_cache(config) if inputs is None else sumo_inputs.relocate(config, inputs)
        scenario = Scenario.model_validate(config)
    except ValidationError as exc:
        raise LogError(path, f"its scenario no longer validates ({exc.error_count()} problems)") from None
    except (ValueError, TypeError, KeyError) as exc:
        raise LogError(path, f"its embedded SUMO files are unusable ({exc})") from None
    if sumo and meta.sumo_inputs is None:
        why = sumo_inputs.check_named_files(scenario, meta.world_hash)
        if why is not None:
            raise LogError(path, f"{why}; it was written before logs carried their SUMO files, so it replays "
                                 "only from the very files it was recorded with")  # fmt: skip
    return scenario


def replay(
    path: str | Path,
    *,
    episode: int = 0,
    verify: bool = False,
    video: str | Path | None = None,
    engine: Engine | None = None,
) -> ReplayResult:
    """Re-simulate one logged episode from its seed and executed actions.

    ``engine`` re-simulates a highway-env log on that engine instead of the one it was recorded
    on: ``Engine.STOCK`` with ``verify`` checks a fast-engine log against stock highway-env.
    """
    path = Path(path)
    if video is not None and Path(video).suffix.lower() not in (".gif", ".mp4"):
        raise LogError(video, "--video: use a .gif or .mp4 path")
    entries = episodes(path)
    if not 0 <= episode < len(entries):
        raise LogError(path, f"--episode {episode}: the log has {len(entries)} complete episodes")
    start = entries[episode].start
    scenario = scenario_of(path)
    if engine is not None:
        if scenario.road is None:
            raise LogError(path, f"--engine {engine.value}: only highway-env logs have engines")
        scenario = scenario.model_copy(update={"road": scenario.road.model_copy(update={"engine": engine})})
    actions, worlds, lanes, inside = [], [], (), {}
    topics = [Topic.ROAD, Topic.WORLD, Topic.EXECUTED_ACTION] + ([Topic.SUBSTEP_WORLD] if verify else [])
    for topic, _, message in iter_messages(path, topics):
        if message.episode != start.episode:
            continue
        if topic == Topic.ROAD:
            lanes = codec.lanes_from_message(message)
        elif topic == Topic.WORLD:
            worlds.append(message)
        elif topic == Topic.SUBSTEP_WORLD:
            inside.setdefault(message.step, []).append(message)
        else:
            actions.append(codec.action_from_message(message))
    driver = EgoDriver(start.ego_driver)
    frames = []
    divergence = None
    with make_backend(scenario) as backend:
        backend.record_substeps(bool(inside))
        world = backend.reset(int(start.seed), ego_driver=driver)
        for k in range(len(actions) + 1):
            if video is not None:
                frames.append(backend.render())
            if verify:
                equal, field = world.same_as(codec.world_from_message(worlds[k], lanes))
                if not equal:
                    divergence = (k, field)
                    break
            if k == len(actions):
                break
            result = backend.step(None if driver is EgoDriver.NATIVE else actions[k])
            if inside and (divergence := substep_divergence(k, result.substeps, inside.get(k, []), lanes)):
                break
            world = result.world
    out = None
    if video is not None:
        out = Path(video)
        _write_video(out, frames, fps=scenario.timing.decision_hz)
    return ReplayResult(
        episode=int(start.episode), seed=int(start.seed), steps=len(actions), divergence=divergence, video=out
    )


def substep_divergence(step: int, simulated: tuple, logged: list, lanes: tuple) -> tuple[int, str] | None:
    """``(step, "physics step j: field")`` where decision ``step``'s re-simulated physics steps first differ
    from the logged ``World`` messages; None when all agree."""
    if len(simulated) != len(logged):
        return step, f"physics steps ({len(simulated)} re-simulated, {len(logged)} logged)"
    for j, (world, message) in enumerate(zip(simulated, logged, strict=True), start=1):
        equal, field = world.same_as(codec.world_from_message(message, lanes))
        if not equal:
            return step, f"physics step {j}: {field}"
    return None


def _write_video(path: Path, frames: list, *, fps: int) -> None:
    import imageio.v3 as iio

    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix.lower() == ".gif":
        iio.imwrite(path, frames, duration=1000 / max(fps, 1), loop=0)
    elif path.suffix.lower() == ".mp4":
        try:
            iio.imwrite(path, frames, fps=max(fps, 1), codec="libx264")
        except Exception as exc:  # imageio-ffmpeg missing or ffmpeg failing
            raise LogError(path, f"cannot write mp4 ({exc}); use a .gif path") from None
    else:
        raise LogError(path, "--video: use a .gif or .mp4 path")
