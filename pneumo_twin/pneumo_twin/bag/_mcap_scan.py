"""Scan one MCAP file defensively, record by record, on the installed ``mcap`` parsers.

The record framing (opcode + length) is walked here, so that damage can be skipped; each record
is parsed by ``mcap.records`` (``Schema.read``, ``Channel.read``, ``Chunk.read``, ...) and each
chunk is decompressed and CRC-checked by ``mcap.stream_reader.breakup_chunk(validate_crc=True)``.
A damaged chunk is reported and skipped as a whole; broken framing is resynchronised on the
next chunk the summary's chunk index names or, without a summary, on the next offset where a
chunk with a valid CRC starts; a file whose magic bytes are damaged is read from its header
record, or resynchronised the same way. Every loss is also yielded in the record stream as a
:class:`Lost` marker, so that the reader can tell which messages surround it.

Private to :mod:`pneumo_twin.bag`: :class:`FileScan`, :class:`Lost`.
"""

from __future__ import annotations

import io
import mmap
import struct
import zlib
from dataclasses import dataclass
from pathlib import Path

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, ChunkIndex, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import CRCValidationError, breakup_chunk, get_chunk_data_stream

from pneumo_twin.bag.writer import CHANNEL_RECORD_NAME

__all__ = ["FileScan", "Lost", "MAGIC", "format_time"]

MAGIC = b"\x89MCAP0\r\n"
_RECORD = struct.Struct("<BQ")
_FOOTER_SIZE = 1 + 8 + 20
_CHUNK_TIMES = struct.Struct("<QQQI")  # start, end, uncompressed size, CRC
_LARGEST_CHUNK = 1 << 30  # uncompressed bytes a chunk header may claim [B]
_OPCODES = {int(op): op.name.lower().replace("_", " ") for op in Opcode}
# What mcap's parsers raise on a damaged record, besides its own McapError.
_PARSE_ERRORS = (McapError, EOFError, struct.error, UnicodeDecodeError, ValueError,
                 IndexError, KeyError, RuntimeError, MemoryError, OverflowError)
try:
    import zstandard

    _PARSE_ERRORS += (zstandard.ZstdError,)
except ImportError:  # pragma: no cover - zstandard is in the lock
    pass


def format_time(ns):
    """ISO 8601 UTC text of a time [ns since the UNIX epoch], to the microsecond."""
    import datetime

    try:
        moment = datetime.datetime.fromtimestamp(ns / 1e9, tz=datetime.UTC)
    except (OverflowError, OSError, ValueError):
        return f"{ns} ns"
    return moment.strftime("%Y-%m-%dT%H:%M:%S.%fZ")


@dataclass(frozen=True)
class Lost:
    """Marker in the record stream: data lost here (``index`` of its problem in the list)."""

    index: int
    open_ended: bool = False


def _stream(content):
    return ReadDataStream(io.BytesIO(bytes(content)))


class _ChunkError(Exception):
    """A chunk that fails decompression, CRC or parsing (reason in args[0])."""


def _chunk_records(content):
    """``(schemas, channels, messages)`` of an intact chunk record body; _ChunkError if not."""
    try:
        chunk = Chunk.read(_stream(content))
    except _PARSE_ERRORS:
        raise _ChunkError("chunk header is damaged") from None
    if chunk.uncompressed_size > _LARGEST_CHUNK:
        raise _ChunkError(f"chunk header claims {chunk.uncompressed_size} B uncompressed")
    try:
        records = breakup_chunk(chunk, validate_crc=True)
    except CRCValidationError:
        raise _ChunkError("CRC mismatch") from None
    except _PARSE_ERRORS as error:
        raise _ChunkError(f"{chunk.compression or 'uncompressed'} data is damaged "
                          f"({type(error).__name__})") from None
    schemas = [r for r in records if isinstance(r, Schema)]
    channels = [r for r in records if isinstance(r, Channel)]
    messages = [r for r in records if isinstance(r, Message)]
    return schemas, channels, messages


def _chunk_stream(content):
    """The records of an intact chunk record body, parsed as they are consumed.

    Decompression and the CRC are checked before the first record (``_ChunkError`` if they
    fail), so the records are the ones written and parsing them one by one spreads the work
    over the messages (a reader that publishes as it reads, like ``replay``, is not held up for
    a whole chunk). A chunk without a CRC is parsed whole first (``breakup_chunk``), so that a
    damaged one is still skipped as a whole.
    """
    try:
        chunk = Chunk.read(_stream(content))
    except _PARSE_ERRORS:
        raise _ChunkError("chunk header is damaged") from None
    if chunk.uncompressed_size > _LARGEST_CHUNK:
        raise _ChunkError(f"chunk header claims {chunk.uncompressed_size} B uncompressed")
    if not chunk.uncompressed_crc:
        schemas, channels, messages = _chunk_records(content)
        return iter(schemas + channels + messages)
    try:
        stream, length = get_chunk_data_stream(chunk, validate_crc=True)
    except CRCValidationError:
        raise _ChunkError("CRC mismatch") from None
    except _PARSE_ERRORS as error:
        raise _ChunkError(f"{chunk.compression or 'uncompressed'} data is damaged "
                          f"({type(error).__name__})") from None
    return _records_of(stream, length)


def _records_of(stream, length):
    """Schema, Channel and Message records of a decompressed, CRC-checked chunk."""
    while stream.count < length:
        opcode = stream.read1()
        size = stream.read8()
        if opcode == Opcode.MESSAGE:
            yield Message.read(stream, size)
        elif opcode == Opcode.SCHEMA:
            yield Schema.read(stream)
        elif opcode == Opcode.CHANNEL:
            yield Channel.read(stream)
        else:
            stream.read(size)


@dataclass
class _Summary:
    schemas: dict
    channels: dict
    chunk_offsets: list
    footer_offset: int


class FileScan:
    """Scan one MCAP file; :meth:`records` yields its intact messages and :class:`Lost` marks.

    Parameters
    ----------
    path : str or os.PathLike
    problems : list
        Problems are appended to it (as ``Problem`` objects made by ``make_problem``).
    known_types : dict
        ``topic -> type name`` from ``metadata.yaml``, to rebuild a missing schema.
    make_problem : callable
        ``make_problem(file, kind, message, offset, lost_messages) -> Problem``.
    """

    def __init__(self, path, problems, known_types, make_problem):
        self.path = Path(path)
        self.name = str(self.path)
        self.problems = problems
        self.known_types = known_types
        self.make_problem = make_problem
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.backup: dict[int, dict] = {}  # channel records the writer repeated as metadata
        self.rebuilt: dict[int, Schema | None] = {}
        self.profile = None
        self.closed = False  # a valid footer and summary were found

    def problem(self, kind, message, offset=None, lost_messages=None):
        self.problems.append(self.make_problem(self.name, kind, message, offset,
                                               lost_messages))
        return Lost(len(self.problems) - 1)

    # -- summary ---------------------------------------------------------------------------

    def _summary(self, data):
        n = len(data)
        if n < len(MAGIC) * 2 + _FOOTER_SIZE or data[n - 8:] != MAGIC:
            return None
        footer_offset = n - 8 - _FOOTER_SIZE
        opcode, length = _RECORD.unpack_from(data, footer_offset)
        if opcode != Opcode.FOOTER or length != 20:
            return None
        footer = Footer.read(_stream(data[footer_offset + 9:footer_offset + 29]))
        if footer.summary_start == 0:
            return _Summary({}, {}, [], footer_offset)
        if not 8 <= footer.summary_start <= footer_offset:
            self.problem("crc", f"footer at offset {footer_offset} is damaged; summary ignored",
                         footer_offset)
            return None
        if footer.summary_crc and zlib.crc32(
                data[footer.summary_start:footer_offset + 25]) != footer.summary_crc:
            self.problem("crc", f"summary section at offset {footer.summary_start} fails its "
                                "CRC; summary ignored", footer.summary_start)
            return None
        summary = _Summary({}, {}, [], footer_offset)
        pos = footer.summary_start
        try:
            while pos < footer_offset:
                opcode, length = _RECORD.unpack_from(data, pos)
                body, stop = pos + 9, pos + 9 + length
                if stop > footer_offset:
                    break
                if opcode == Opcode.SCHEMA:
                    schema = Schema.read(_stream(data[body:stop]))
                    summary.schemas[schema.id] = schema
                elif opcode == Opcode.CHANNEL:
                    channel = Channel.read(_stream(data[body:stop]))
                    summary.channels[channel.id] = channel
                elif opcode == Opcode.CHUNK_INDEX:
                    index = ChunkIndex.read(_stream(data[body:stop]))
                    summary.chunk_offsets.append(index.chunk_start_offset)
                pos = stop
        except _PARSE_ERRORS:
            self.problem("bad_record", f"summary record at offset {pos} is damaged", pos)
        summary.chunk_offsets.sort()
        return summary

    # -- resynchronisation -------------------------------------------------------------------

    def _resync(self, data, after, summary, limit):
        """Offset of the next readable chunk after ``after`` (None: nothing readable)."""
        if summary is not None and summary.chunk_offsets:
            return next((offset for offset in summary.chunk_offsets if offset > after), None)
        pos = after
        while True:
            pos = data.find(bytes([Opcode.CHUNK]), pos + 1, limit)
            if pos < 0 or pos + 9 + _CHUNK_TIMES.size > limit:
                return None
            length = struct.unpack_from("<Q", data, pos + 1)[0]
            if pos + 9 + length > limit:
                continue
            start, end, size, crc = _CHUNK_TIMES.unpack_from(data, pos + 9)
            if crc == 0 or start > end or size > _LARGEST_CHUNK:
                continue
            try:
                _chunk_records(data[pos + 9:pos + 9 + length])
            except _ChunkError:
                continue
            return pos

    # -- the scan ------------------------------------------------------------------------------

    def _lost_in_chunk(self, data, stop, limit):
        """(count, topics) named by the message index records that follow a chunk."""
        lost, topics, pos = 0, set(), stop
        try:
            while pos + 9 <= limit:
                opcode, length = _RECORD.unpack_from(data, pos)
                if opcode != Opcode.MESSAGE_INDEX or pos + 9 + length > limit:
                    break
                channel_id, entries = struct.unpack_from("<HI", data, pos + 9)
                lost += entries // 16
                channel = self.channels.get(channel_id)
                topics.add(channel.topic if channel else f"channel {channel_id}")
                pos += 9 + length
        except struct.error:
            pass
        return lost, sorted(topics)

    def records(self):
        """Yield every intact :class:`mcap.records.Message` and a :class:`Lost` at each loss."""
        try:
            with open(self.path, "rb") as stream:
                size = stream.seek(0, 2)
                if size == 0:
                    self.problem("truncated", "empty file (nothing was flushed to it)", 0)
                    return
                data = mmap.mmap(stream.fileno(), 0, access=mmap.ACCESS_READ)
        except OSError as error:
            self.problem("not_mcap", f"cannot read: {error.strerror}")
            return
        try:
            yield from self._records(data)
        finally:
            data.close()

    def _start(self, data, summary, limit):
        """Offset of the first record: 8, or a resync when the magic bytes are damaged."""
        if data[:8] == MAGIC:
            return 8
        if len(data) >= 17 and data[8] == Opcode.HEADER:
            length = struct.unpack_from("<Q", data, 9)[0]
            if 17 + length <= limit:
                self.problem("bad_record", "magic bytes at offset 0 are damaged; read from the "
                                           "header record at offset 8", 0)
                return 8
        target = self._resync(data, 0, summary, limit)
        if target is None:
            self.problem("not_mcap", "not an MCAP file (bad magic bytes, and no readable "
                                     "chunk in it)", 0)
            return None
        self.problem("bad_record", f"magic bytes at offset 0 are damaged; resumed at the chunk "
                                   f"at offset {target}", 0)
        return target

    def _records(self, data):
        n = len(data)
        summary = self._summary(data) if n >= 8 else None
        if summary is not None:
            self.closed = True
            self.schemas.update(summary.schemas)
            self.channels.update(summary.channels)
        limit = summary.footer_offset if summary is not None else n
        pos = self._start(data, summary, limit)
        if pos is None:
            return
        if pos != 8:
            yield Lost(len(self.problems) - 1)
        damaged, data_end = data[:8] != MAGIC, None
        while pos < limit:
            if pos + 9 > limit:
                yield self._truncated(pos, limit, "a record header")
                return
            opcode, length = _RECORD.unpack_from(data, pos)
            stop = pos + 9 + length
            valid_opcode = 1 <= opcode <= 15 or opcode >= 0x80
            if not valid_opcode or stop > limit:
                target = self._resync(data, pos, summary, limit)
                if target is None and summary is None and valid_opcode:
                    # The record being written when the file ended (killed writer).
                    yield self._truncated(pos, limit, f"a {_OPCODES.get(opcode, 'record')} "
                                                      "record")
                    return
                damaged = True
                where = f"resumed at offset {target}" if target is not None else \
                    "nothing readable after it"
                yield Lost(self.problem("bad_record", f"damaged record framing at offset {pos} "
                                        f"(opcode {opcode}, length {length}); {where}",
                                        pos).index, open_ended=target is None)
                if target is None:
                    return
                pos = target
                continue
            body = data[pos + 9:stop]
            if opcode == Opcode.CHUNK:
                try:
                    records = _chunk_stream(body)
                except _ChunkError as error:
                    damaged = True
                    yield self._corrupt_chunk(data, pos, stop, limit, str(error.args[0]))
                else:
                    for record in records:
                        if record.__class__ is Message:
                            yield record
                        elif isinstance(record, Schema):
                            self.schemas[record.id] = record
                        else:
                            self.channels[record.id] = record
            elif opcode == Opcode.MESSAGE:
                try:
                    if length < 22:
                        raise ValueError("message record too short")
                    yield Message.read(_stream(body), length)
                except _PARSE_ERRORS:
                    damaged = True
                    yield self.problem("bad_record", f"damaged message record at offset {pos}",
                                       pos)
            elif opcode in (Opcode.SCHEMA, Opcode.CHANNEL, Opcode.METADATA, Opcode.HEADER):
                try:
                    self._header_record(opcode, body)
                except _PARSE_ERRORS:
                    damaged = True
                    yield self.problem("bad_record", f"damaged {_OPCODES[opcode]} record at "
                                                     f"offset {pos}", pos)
            elif opcode == Opcode.DATA_END:
                data_end = pos
                crc = struct.unpack_from("<I", data, pos + 9)[0] if length >= 4 else 0
                if crc and not damaged and zlib.crc32(data[:pos]) != crc:
                    yield self.problem("crc", f"data section fails its CRC (a record outside "
                                              f"the chunks before offset {pos} is damaged)", pos)
                break
            elif opcode == Opcode.FOOTER:
                break
            pos = stop
        if summary is None:
            if data_end is None and pos >= limit:
                yield Lost(self.problem(
                    "truncated", f"file ends at offset {limit} without a summary or footer "
                                 "(not closed: the recorder was killed?); every complete chunk "
                                 "before it is read", limit).index, open_ended=True)
            elif data_end is not None:
                self.problem("truncated", f"file ends after its data section (offset "
                                          f"{data_end}) without a valid summary and footer (not "
                                          "closed, or cut off); every chunk is read", data_end)

    def _truncated(self, pos, limit, what):
        lost = self.problem("truncated", f"file ends inside {what} at offset {pos} "
                                         f"({limit - pos} B of it present; not closed: the "
                                         "recorder was killed?); every complete chunk before it "
                                         "is read", pos)
        return Lost(lost.index, open_ended=True)

    def _corrupt_chunk(self, data, pos, stop, limit, reason):
        try:
            start, end = struct.unpack_from("<QQ", data, pos + 9)
            times = f"log time {format_time(start)} to {format_time(end)}"
        except struct.error:
            times = "log time unknown"
        lost, topics = self._lost_in_chunk(data, stop, limit)
        what = (f"{lost} message(s) on {', '.join(topics)} lost" if topics
                else "its messages are lost")
        return self.problem("corrupt_chunk", f"corrupt chunk at offset {pos} ({reason}; "
                                             f"{times}): {what}, the other chunks are read", pos,
                            lost_messages=lost if topics else None)

    def _header_record(self, opcode, content):
        if opcode == Opcode.SCHEMA:
            schema = Schema.read(_stream(content))
            self.schemas[schema.id] = schema
        elif opcode == Opcode.CHANNEL:
            channel = Channel.read(_stream(content))
            self.channels[channel.id] = channel
        elif opcode == Opcode.METADATA:
            record = Metadata.read(_stream(content))
            if record.name == CHANNEL_RECORD_NAME and "channel_id" in record.metadata:
                self.backup[int(record.metadata["channel_id"])] = record.metadata
        elif opcode == Opcode.HEADER:
            self.profile = Header.read(_stream(content)).profile

    # -- resolution of channels and schemas ---------------------------------------------------

    def channel(self, channel_id):
        """The channel of an id (from the file or the writer's backup records), or None."""
        channel = self.channels.get(channel_id)
        if channel is None and channel_id in self.backup:
            values = self.backup[channel_id]
            channel = Channel(id=channel_id, topic=values["topic"],
                              message_encoding=values.get("message_encoding", "cdr"),
                              schema_id=-channel_id, metadata={
                                  k: values[k] for k in ("offered_qos_profiles",
                                                         "topic_type_hash") if k in values})
            self.channels[channel_id] = channel
            self.schemas[-channel_id] = Schema(
                id=-channel_id, name=values.get("schema_name", ""),
                encoding=values.get("schema_encoding", "ros2msg"),
                data=values.get("schema_data", "").encode("utf-8"))
        return channel

    def schema(self, channel, full_definition, normalize_type, definition_error):
        """The schema of a channel; rebuilt from the installed type when missing, else None."""
        schema = self.schemas.get(channel.schema_id)
        if schema is not None and schema.data and schema.encoding:
            return schema
        if channel.id in self.rebuilt:
            return self.rebuilt[channel.id]
        backup = self.backup.get(channel.id)
        type_name = (backup or {}).get("schema_name") or (schema.name if schema else "") \
            or self.known_types.get(channel.topic, "")
        rebuilt = None
        reason = "and its type is not named anywhere"
        if backup and backup.get("schema_data"):
            rebuilt = Schema(id=channel.schema_id, name=backup["schema_name"],
                             encoding=backup.get("schema_encoding", "ros2msg"),
                             data=backup["schema_data"].encode("utf-8"))
            source = "the writer's channel record"
        elif type_name:
            try:
                text = full_definition(type_name)
                rebuilt = Schema(id=channel.schema_id, name=normalize_type(type_name),
                                 encoding="ros2msg", data=text.encode("utf-8"))
                source = f"the installed {normalize_type(type_name)}"
            except definition_error as error:
                reason = f"and {error.reason}"
        what = (f"schema id {channel.schema_id} of topic {channel.topic} is "
                f"{'empty' if schema is not None else 'missing'}")
        if rebuilt is not None:
            self.problem("schema_rebuilt", f"{what}; rebuilt from {source}")
        else:
            self.problem("missing_schema", f"{what} {reason}: its messages are not read")
        self.rebuilt[channel.id] = rebuilt
        return rebuilt
