"""Read drive-il logs: validate, iterate messages, list episodes, summarise, recover damaged files.

Every failure a user can cause (a missing, empty, truncated, corrupted, foreign or
too-new file) is a :class:`LogError` whose message starts with the file name.
A file whose summary is missing (a run that was killed) is read by a linear scan;
one with a corrupt chunk is refused, and ``drive-il logs recover`` writes a clean
copy with every intact, complete episode.
"""

from __future__ import annotations

import io
import json
from collections import Counter
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter

from drive_il.errors import DriveILError
from drive_il.jobs import files
from drive_il.recording.schema import PACKAGE, SCHEMA_VERSION, message_class
from drive_il.recording.sumo_inputs import METADATA_KEY
from drive_il.recording.writer import METADATA_NAME, PROFILE, Topic, existing_parts
from drive_il.sensors.spec import FeatureSpec

MCAP_MAGIC = b"\x89MCAP0\r\n"


class LogError(DriveILError):
    """A log file cannot be used; the message names the file and what is wrong."""

    def __init__(self, path: str | Path, message: str) -> None:
        self.path = str(path)
        super().__init__(f"{path}: {message}")


@dataclass(frozen=True)
class LogMetadata:
    """The ``drive_il`` metadata record every log starts with."""

    schema_version: int
    drive_il_version: str
    scenario_name: str
    scenario_hash: str
    world_hash: str
    scenario_config: dict
    backend: str
    backend_version: str
    action_space: str
    sensor_spec: FeatureSpec
    command: str
    sumo_inputs: dict | None = None
    """A SUMO log's input files by field (:mod:`.sumo_inputs`); None in other logs and older ones."""

    @classmethod
    def parse(cls, path: Path, data: dict[str, str]) -> LogMetadata:
        try:
            version = int(data["schema_version"])
        except (KeyError, ValueError):
            raise LogError(path, "drive_il metadata has no valid schema_version") from None
        if version > SCHEMA_VERSION:
            raise LogError(
                path,
                f"written with log schema version {version}, newer than this drive-il reads "
                f"({SCHEMA_VERSION}); upgrade drive-il to read it",
            )
        try:
            return cls(
                schema_version=version,
                drive_il_version=data["drive_il_version"],
                scenario_name=data["scenario_name"],
                scenario_hash=data["scenario_hash"],
                world_hash=data["world_hash"],
                scenario_config=json.loads(data["scenario_config"]),
                backend=data["backend"],
                backend_version=data["backend_version"],
                action_space=data["action_space"],
                sensor_spec=FeatureSpec.from_json(json.loads(data["sensor_spec"])),
                command=data.get("command", ""),
                sumo_inputs=json.loads(data[METADATA_KEY]) if METADATA_KEY in data else None,
            )
        except (KeyError, ValueError) as exc:
            raise LogError(path, f"drive_il metadata is malformed ({exc})") from None


@dataclass
class Scan:
    """What a linear pass over a file found, chunk by chunk (see :func:`scan`)."""

    metadata: dict[str, str] | None = None
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    messages: list[Message] = field(default_factory=list)
    complete: bool = False
    """The file ends with a footer: it was closed properly."""
    bad_chunks: int = 0
    stopped_at: int | None = None
    """Byte offset where reading had to stop (truncation, or garbage), if it did."""


def _check_file(path: Path) -> None:
    if not path.exists():
        parts = existing_parts(path)
        hint = (
            f" (a collection with several workers writes parts: {' '.join(map(str, parts))})" if parts else ""
        )
        raise LogError(path, f"no such file{hint}")
    if path.is_dir():
        raise LogError(path, "is a directory, not a log file")
    if path.stat().st_size == 0:
        raise LogError(path, "empty file")
    with open(path, "rb") as f:
        if f.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            raise LogError(path, "not an MCAP file (bad magic bytes)")


def scan(path: str | Path) -> Scan:
    """Read every record in order, validating each chunk's CRC; never raises on damage."""
    path = Path(path)
    _check_file(path)
    result = Scan()
    with open(path, "rb") as f:
        reader = StreamReader(f, emit_chunks=True, record_size_limit=path.stat().st_size)
        try:
            for record in reader.records:
                if isinstance(record, Chunk):
                    try:
                        inner = breakup_chunk(record, validate_crc=True)
                    except Exception:  # corrupt compressed data or CRC mismatch: lose this chunk only
                        result.bad_chunks += 1
                        continue
                    for item in inner:
                        _absorb(result, item)
                else:
                    _absorb(result, record)
                if isinstance(record, Footer):
                    result.complete = True
        except Exception:  # truncated or garbled: keep what was read so far
            result.stopped_at = f.tell()
    return result


def _absorb(result: Scan, record: object) -> None:
    if isinstance(record, Schema):
        result.schemas[record.id] = record
    elif isinstance(record, Channel):
        result.channels[record.id] = record
    elif isinstance(record, Message):
        result.messages.append(record)
    elif isinstance(record, Metadata) and record.name == METADATA_NAME:
        result.metadata = dict(record.metadata)


def read_metadata(path: str | Path) -> LogMetadata:
    path = Path(path)
    _check_file(path)
    try:
        with open(path, "rb") as f:
            reader = make_reader(f)
            if reader.get_summary() is not None:
                for record in reader.iter_metadata():
                    if record.name == METADATA_NAME:
                        return LogMetadata.parse(path, dict(record.metadata))
    except LogError:
        raise
    except Exception:  # no usable summary: fall back to scanning
        pass
    found = scan(path).metadata
    if found is None:
        raise LogError(path, "not a drive-il log (no drive_il metadata)")
    return LogMetadata.parse(path, found)


def _decode(path: Path, schema_name: str, data: bytes):
    name = schema_name.removeprefix(f"{PACKAGE}.")
    try:
        if schema_name.startswith(f"{PACKAGE}."):
            return message_class(name).FromString(data)
        from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate

        return SceneUpdate.FromString(data)
    except Exception as exc:
        raise LogError(path, f"cannot decode a {schema_name} message ({type(exc).__name__})") from None


def iter_messages(path: str | Path, topics: Iterable[str]) -> Iterator[tuple[str, int, object]]:
    """``(topic, log_time_ns, message)`` for the given topics, in file order.

    Uses the summary's chunk index to read only the chunks that hold those topics;
    without a summary (a killed run) it scans the file. A corrupt file is a LogError.
    """
    path = Path(path)
    read_metadata(path)
    wanted = set(topics)
    try:
        with open(path, "rb") as f:
            reader = make_reader(f)
            summary = reader.get_summary()
            if summary is not None and summary.chunk_indexes:
                for schema, channel, message in reader.iter_messages(topics=list(wanted)):
                    yield channel.topic, message.log_time, _decode(path, schema.name, message.data)
                return
    except LogError:
        raise
    except Exception as exc:
        raise LogError(
            path, f"damaged ({type(exc).__name__}: {exc}); `drive-il logs recover` saves what is intact"
        ) from None
    found = scan(path)
    if found.bad_chunks:
        raise LogError(
            path, f"{found.bad_chunks} corrupt chunk(s); `drive-il logs recover` saves what is intact"
        )
    for message in found.messages:
        channel = found.channels.get(message.channel_id)
        if channel is not None and channel.topic in wanted:
            schema = found.schemas[channel.schema_id]
            yield channel.topic, message.log_time, _decode(path, schema.name, message.data)


@dataclass(frozen=True)
class EpisodeEntry:
    """One complete episode of a log: its start and end messages."""

    start: object
    end: object


def episodes(path: str | Path) -> list[EpisodeEntry]:
    """Every complete episode (one with an end), in order."""
    starts, entries = {}, []
    for topic, _, message in iter_messages(path, [Topic.EPISODE_START, Topic.EPISODE_END]):
        if topic == Topic.EPISODE_START:
            starts[message.episode] = message
        elif message.episode in starts:
            entries.append(EpisodeEntry(start=starts[message.episode], end=message))
    return entries


def info(path: str | Path) -> dict:
    """What ``drive-il logs info`` prints about one file."""
    path = Path(path)
    meta = read_metadata(path)
    found = scan(path)
    if found.bad_chunks or found.stopped_at is not None:
        damage = f"{found.bad_chunks} corrupt chunk(s)" if found.bad_chunks else "truncated"
        raise LogError(
            path, f"{damage}; `drive-il logs recover {path} --out FIXED.mcap` saves what is intact"
        )
    counts = Counter(found.channels[m.channel_id].topic for m in found.messages)
    ends, starts = _decoded(found, path, Topic.EPISODE_END), _decoded(found, path, Topic.EPISODE_START)
    raw = sum(len(m.data) for m in found.messages)
    size = path.stat().st_size
    return {
        "file": str(path),
        "scenario": meta.scenario_name,
        "scenario_hash": meta.scenario_hash[:12],
        "backend": meta.backend_version,
        "drive_il": meta.drive_il_version,
        "schema_version": meta.schema_version,
        "complete": found.complete,
        "episodes": len(ends),
        "episodes_started": len(starts),
        "steps": int(sum(e.steps for e in ends)),
        "policies": dict(Counter(s.policy for s in starts)),
        "rounds": sorted({s.round for s in starts}),
        "collisions": int(sum(e.collided for e in ends)),
        "topics": dict(sorted(counts.items())),
        "size_bytes": size,
        "compression_ratio": raw / size if size else float("nan"),
        "sensor": meta.sensor_spec.sensor,
        "command": meta.command,
    }


def _decoded(found: Scan, path: Path, topic: str) -> list:
    """Every message of ``topic`` in a scan, decoded."""
    out = []
    for m in found.messages:
        channel = found.channels[m.channel_id]
        if channel.topic == topic:
            out.append(_decode(path, found.schemas[channel.schema_id].name, m.data))
    return out


@dataclass(frozen=True)
class RecoverReport:
    episodes_kept: int
    episodes_lost: int
    bad_chunks: int
    truncated: bool


def recover(source: str | Path, target: str | Path) -> RecoverReport:
    """Copy every intact, complete episode of ``source`` into a new, indexed ``target``."""
    source, target = Path(source), Path(target)
    found = scan(source)
    if found.metadata is None:
        raise LogError(source, "no drive_il metadata survived: nothing to recover")
    LogMetadata.parse(source, found.metadata)
    topic_of = {cid: c.topic for cid, c in found.channels.items()}
    episode_of = _episode_reader(found, source)
    seen: set[int] = set()
    present: dict[str, set[int]] = {
        Topic.EPISODE_START: set(),
        Topic.EPISODE_END: set(),
        Topic.EPISODE_SAMPLES: set(),
    }
    worlds: dict[int, int] = {}
    steps: dict[int, int] = {}
    for message in found.messages:
        topic, episode = topic_of.get(message.channel_id), episode_of(message)
        if episode is None:
            continue
        seen.add(episode)
        if topic in present:
            present[topic].add(episode)
        if topic == Topic.WORLD:
            worlds[episode] = worlds.get(episode, 0) + 1
        if topic == Topic.EPISODE_END:
            steps[episode] = _decode(
                source, found.schemas[found.channels[message.channel_id].schema_id].name, message.data
            ).steps
    # Intact: its start, end and samples survived, and every step's world (one per step plus the final one).
    keep = {
        e
        for e in present[Topic.EPISODE_START] & present[Topic.EPISODE_END] & present[Topic.EPISODE_SAMPLES]
        if worlds.get(e, 0) == steps.get(e, -2) + 1
    }
    all_started = seen
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        open(target, "ab").close()
    except OSError as exc:
        raise LogError(target, f"cannot write: {exc.strerror}") from None
    buffer = io.BytesIO()
    with buffer as f:
        writer = McapWriter(f, compression=CompressionType.ZSTD)
        writer.start(profile=PROFILE, library="drive-il recover")
        writer.add_metadata(METADATA_NAME, found.metadata)
        schema_ids, channel_ids = {}, {}
        last_episode = None
        for message in found.messages:
            channel = found.channels.get(message.channel_id)
            if channel is None or channel.schema_id not in found.schemas:
                continue
            episode = episode_of(message)
            if episode not in keep:
                continue
            if last_episode is not None and episode != last_episode:
                writer.flush()
            last_episode = episode
            if channel.schema_id not in schema_ids:
                s = found.schemas[channel.schema_id]
                schema_ids[channel.schema_id] = writer.register_schema(s.name, s.encoding, s.data)
            if channel.id not in channel_ids:
                channel_ids[channel.id] = writer.register_channel(
                    channel.topic,
                    channel.message_encoding,
                    schema_ids[channel.schema_id],
                    dict(channel.metadata),
                )
            writer.add_message(channel_ids[channel.id], message.log_time, message.data, message.publish_time)
        writer.finish()
        files.write_bytes(target, buffer.getvalue())
    return RecoverReport(
        episodes_kept=len(keep),
        episodes_lost=len(all_started - keep),
        bad_chunks=found.bad_chunks,
        truncated=found.stopped_at is not None or not found.complete,
    )


def _episode_reader(found: Scan, path: Path):
    """A function giving the episode number of any drive-il message (None for others)."""
    names = {
        cid: found.schemas[c.schema_id].name
        for cid, c in found.channels.items()
        if c.schema_id in found.schemas
    }

    def episode_of(message: Message) -> int | None:
        name = names.get(message.channel_id, "")
        if name.startswith(f"{PACKAGE}."):
            return _decode(path, name, message.data).episode
        return _scene_episode(message)

    # Scene messages carry no episode number: they belong to the episode whose window holds them.
    windows = []
    for message in found.messages:
        if names.get(message.channel_id) == f"{PACKAGE}.EpisodeStart":
            windows.append((message.log_time, _decode(path, names[message.channel_id], message.data).episode))
    windows.sort()

    def _scene_episode(message: Message) -> int | None:
        owner = None
        for start, episode in windows:
            if start <= message.log_time:
                owner = episode
        return owner

    return episode_of
