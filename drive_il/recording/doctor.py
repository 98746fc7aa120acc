"""``drive-il logs check``: the structural checks ``mcap doctor`` makes, on drive-il's own reading of the file.

A log that a reader cannot trust should fail loudly before anyone trains on it. Each problem is one
line naming the byte offset and what is wrong:

- the magic at both ends; a Header first; DataEnd and a Footer, in that order, at the end;
- schema ids non-zero and unique, channels unique, each channel's schema defined before it;
- no message before its channel; ``log_time`` non-decreasing per channel;
- every chunk: its CRC, its uncompressed size, its start and end times; the message indexes after it
  pointing exactly at its messages;
- the summary's chunk indexes pointing at the chunks and their message indexes;
- the data section's and the summary's CRCs (where the writer set them).
"""

from __future__ import annotations

import io
import zlib
from dataclasses import dataclass
from pathlib import Path

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, ChunkIndex, DataEnd, Footer, Message, MessageIndex, Schema
from mcap.stream_reader import get_chunk_data_stream

MAGIC = b"\x89MCAP0\r\n"
_HEAD = 9  # opcode (1 byte) + record length (8 bytes)


@dataclass(frozen=True)
class Record:
    offset: int
    opcode: int
    body: bytes


def split_records(data: bytes, start: int, end: int) -> tuple[list[Record], str | None]:
    """The records between byte ``start`` and ``end``, and a problem if the last one is cut short."""
    out, pos = [], start
    while pos < end:
        if pos + _HEAD > end:
            return out, f"byte {pos}: a record header runs past the end"
        length = int.from_bytes(data[pos + 1 : pos + _HEAD], "little")
        if pos + _HEAD + length > end:
            return out, f"byte {pos}: a record of {length} bytes runs past the end (the file was cut short)"
        out.append(Record(pos, data[pos], data[pos + _HEAD : pos + _HEAD + length]))
        pos += _HEAD + length
    return out, None


def _parse(record: Record, cls):
    stream = ReadDataStream(io.BytesIO(record.body))
    return cls.read(stream, len(record.body)) if cls is Message else cls.read(stream)


def check_log(path: Path) -> list[str]:
    """Every problem found in the MCAP file at ``path`` (empty when it is sound)."""
    data = Path(path).read_bytes()
    if not data.startswith(MAGIC):
        return ["byte 0: no MCAP magic: not an MCAP file"]
    if not data.endswith(MAGIC):
        return [
            f"byte {len(data)}: no closing magic: the file was cut short (drive-il logs recover repairs it)"
        ]
    records, cut = split_records(data, len(MAGIC), len(data) - len(MAGIC))
    problems = [cut] if cut else []
    if not records or records[0].opcode != Opcode.HEADER:
        problems.append(f"byte {len(MAGIC)}: the first record is not a Header")
    if len(records) < 2 or records[-1].opcode != Opcode.FOOTER:
        return [*problems, "the last record is not a Footer"]
    ends = [k for k, r in enumerate(records) if r.opcode == Opcode.DATA_END]
    if len(ends) != 1:
        return [*problems, f"{len(ends)} DataEnd records (expected 1)"]
    data_records, summary = records[: ends[0]], records[ends[0] + 1 : -1]
    problems += _check_data(data_records)
    problems += _check_summary(data, summary, {r.offset: r for r in data_records})
    problems += _check_crcs(data, records[ends[0]], records[-1])
    return problems


def _check_data(records: list[Record]) -> list[str]:
    problems: list[str] = []
    schemas: dict[int, bytes] = {}
    channels: dict[int, Channel] = {}
    last_time: dict[int, int] = {}

    def see(r: Record, where: str) -> None:
        if r.opcode == Opcode.SCHEMA:
            s = _parse(r, Schema)
            if s.id == 0:
                problems.append(f"{where}: schema id 0 is reserved")
            elif s.id in schemas and schemas[s.id] != r.body:
                problems.append(f"{where}: schema {s.id} defined twice, differently")
            schemas[s.id] = r.body
        elif r.opcode == Opcode.CHANNEL:
            c = _parse(r, Channel)
            if c.schema_id != 0 and c.schema_id not in schemas:
                problems.append(
                    f"{where}: channel {c.id} ({c.topic}) names schema {c.schema_id} before it is defined"
                )
            if c.id in channels and channels[c.id] != c:
                problems.append(f"{where}: channel {c.id} defined twice, differently")
            channels[c.id] = c
        elif r.opcode == Opcode.MESSAGE:
            m = _parse(r, Message)
            if m.channel_id not in channels:
                problems.append(f"{where}: a message on channel {m.channel_id} before the channel")
            elif m.log_time < last_time.get(m.channel_id, m.log_time):
                problems.append(f"{where}: log_time goes back on {channels[m.channel_id].topic}")
            last_time[m.channel_id] = max(m.log_time, last_time.get(m.channel_id, m.log_time))

    pending: dict[int, int] | None = None  # the last chunk's message offsets by channel, for its indexes
    for r in records:
        if r.opcode == Opcode.CHUNK:
            pending = _check_chunk(r, see, problems)
        elif r.opcode == Opcode.MESSAGE_INDEX:
            index = _parse(r, MessageIndex)
            if pending is None:
                problems.append(f"byte {r.offset}: a message index with no chunk before it")
                continue
            indexed = {(t, o) for t, o in index.records}
            actual = {(t, o) for o, (c, t) in pending.items() if c == index.channel_id}
            if indexed != actual:
                problems.append(f"byte {r.offset}: the message index of channel {index.channel_id} does not match "
                                f"its chunk ({len(indexed)} entries, {len(actual)} messages)")  # fmt: skip
        else:
            see(r, f"byte {r.offset}")
    return problems


def _check_chunk(r: Record, see, problems: list[str]) -> dict[int, tuple[int, int]]:
    """Check one chunk and its records; its messages as ``{offset in chunk: (channel, log_time)}``."""
    chunk = _parse(r, Chunk)
    where = f"byte {r.offset} (chunk)"
    try:
        stream, length = get_chunk_data_stream(chunk, validate_crc=True)
        payload = stream.read(length)
    except Exception as exc:
        problems.append(f"{where}: cannot decompress or the CRC is wrong: {exc}")
        return {}
    if len(payload) != chunk.uncompressed_size:
        problems.append(
            f"{where}: {len(payload)} bytes uncompressed, the chunk says {chunk.uncompressed_size}"
        )
    inner, cut = split_records(payload, 0, len(payload))
    if cut:
        problems.append(f"{where}: {cut}")
    messages: dict[int, tuple[int, int]] = {}
    for record in inner:
        see(record, f"{where} +{record.offset}")
        if record.opcode == Opcode.MESSAGE:
            m = _parse(record, Message)
            messages[record.offset] = (m.channel_id, m.log_time)
    times = [t for _, t in messages.values()]
    if times and (min(times), max(times)) != (chunk.message_start_time, chunk.message_end_time):
        problems.append(f"{where}: its start and end times do not match its messages")
    return messages


def _check_summary(data: bytes, summary: list[Record], by_offset: dict[int, Record]) -> list[str]:
    problems = []
    for r in summary:
        if r.opcode != Opcode.CHUNK_INDEX:
            continue
        index = _parse(r, ChunkIndex)
        target = by_offset.get(index.chunk_start_offset)
        if target is None or target.opcode != Opcode.CHUNK or _HEAD + len(target.body) != index.chunk_length:
            problems.append(
                f"byte {r.offset}: a chunk index points at no chunk (offset {index.chunk_start_offset})"
            )
        for channel, offset in index.message_index_offsets.items():
            found = by_offset.get(offset)
            if (
                found is None
                or found.opcode != Opcode.MESSAGE_INDEX
                or _parse(found, MessageIndex).channel_id != channel
            ):
                problems.append(
                    f"byte {r.offset}: a chunk index points at no message index for channel {channel}"
                )
    return problems


def _check_crcs(data: bytes, data_end: Record, footer_record: Record) -> list[str]:
    problems = []
    crc = _parse(data_end, DataEnd).data_section_crc
    if crc and zlib.crc32(data[: data_end.offset]) != crc:
        problems.append(f"byte {data_end.offset}: the data section's CRC does not match")
    footer = _parse(footer_record, Footer)
    if footer.summary_crc and footer.summary_start:
        covered = data[footer.summary_start : footer_record.offset + _HEAD + 16]
        if zlib.crc32(covered) != footer.summary_crc:
            problems.append(f"byte {footer_record.offset}: the summary's CRC does not match")
    return problems
