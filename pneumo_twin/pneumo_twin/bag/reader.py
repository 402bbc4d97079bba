"""Read rosbag2 MCAP bags defensively: validate every chunk, report damage, recover the rest.

The reader walks an MCAP file record by record (the summary-less path, so it also reads a file
that was never closed), checks the CRC of every chunk and of the data section, and yields only
messages from intact chunks: a damaged chunk is reported (file, offset, log-time range, the
topics and message counts its index names) and skipped as a whole, never read back as wrong
numbers. Framing damage (a broken record length) is skipped by jumping to the next chunk that
the summary's chunk index names, or, without a summary, to the next offset where a chunk with
a valid CRC starts. A file that ends without a footer (the recorder was killed) is read up to
its last complete record. A channel whose schema is missing is decoded with the definition of
the installed type when ``metadata.yaml`` (or the writer's channel records) names the type.

Each problem is one :class:`Problem` line; nothing raises for a damaged file.

Offers
------
Problem
    One line describing one problem (file, offset, what was lost).
BagMessage
    A serialised message with its topic, type and times [ns since the UNIX epoch].
BagReader
    Topics, messages and problems of a bag directory (or a single ``.mcap`` file).
RecoveryReport, recover_bag
    Rewrite what is readable of a bag into a new, complete bag directory.
bag_files
    The storage files of a bag, in order.
format_time
    ``ns since the UNIX epoch`` -> ISO 8601 UTC text.
"""

from __future__ import annotations

import datetime
import mmap
import re
import struct
import zlib
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from pneumo_twin.bag.metadata import (METADATA_FILE, MetadataError, TopicInfo, read_metadata)
from pneumo_twin.bag.msgdef import MessageDefinitionError, full_definition, normalize_type

__all__ = ["Problem", "BagMessage", "BagReader", "RecoveryReport", "recover_bag", "bag_files",
           "format_time", "BagError"]

_MAGIC = b"\x89MCAP0\r\n"
_HEADER, _FOOTER, _SCHEMA, _CHANNEL, _MESSAGE, _CHUNK, _MESSAGE_INDEX, _CHUNK_INDEX = range(1, 9)
_ATTACHMENT, _ATTACHMENT_INDEX, _STATISTICS, _METADATA, _METADATA_INDEX = range(9, 14)
_SUMMARY_OFFSET, _DATA_END = 14, 15
_NAMES = {1: "header", 2: "footer", 3: "schema", 4: "channel", 5: "message", 6: "chunk",
          7: "message index", 8: "chunk index", 9: "attachment", 10: "attachment index",
          11: "statistics", 12: "metadata", 13: "metadata index", 14: "summary offset",
          15: "data end"}
_U16, _U32, _U64 = struct.Struct("<H"), struct.Struct("<I"), struct.Struct("<Q")
_RECORD = struct.Struct("<BQ")
_MESSAGE_HEAD = struct.Struct("<HIQQ")
_CHUNK_HEAD = struct.Struct("<QQQI")
_FOOTER_SIZE = 1 + 8 + 20
_CHANNEL_RECORD_NAME = "pneumo_twin.channel"


class BagError(ValueError):
    """A bag that cannot be opened at all (no such path, no storage file)."""


def format_time(ns):
    """ISO 8601 UTC text of a time [ns since the UNIX epoch], to the microsecond."""
    try:
        moment = datetime.datetime.fromtimestamp(ns / 1e9, tz=datetime.timezone.utc)
    except (OverflowError, OSError, ValueError):
        return f"{ns} ns"
    return moment.strftime("%Y-%m-%dT%H:%M:%S.%fZ")


@dataclass(frozen=True)
class Problem:
    """One problem found while reading a bag.

    Attributes
    ----------
    file : str
        The storage file (or the bag directory for bag-level problems).
    kind : str
        ``"corrupt_chunk"``, ``"truncated"``, ``"missing_schema"``, ``"missing_channel"``,
        ``"bad_record"``, ``"crc"``, ``"metadata"``, ``"not_mcap"``, ``"schema_rebuilt"``.
    message : str
        One line for the user.
    offset : int or None
        Byte offset in ``file`` [B].
    """

    file: str
    kind: str
    message: str
    offset: int | None = None

    def __str__(self):
        return f"{self.file}: {self.message}"


@dataclass(frozen=True)
class BagMessage:
    """A serialised message read from a bag.

    Attributes
    ----------
    topic : str
    type : str
        ``pkg/msg/Type`` (the schema name).
    data : bytes
        CDR payload.
    log_time : int
        Receive time [ns since the UNIX epoch].
    publish_time : int
        Header stamp (or receive time) [ns].
    sequence : int
    file : str
        Storage file it came from.
    """

    topic: str
    type: str
    data: bytes
    log_time: int
    publish_time: int
    sequence: int
    file: str


@dataclass
class _Schema:
    id: int
    name: str
    encoding: str
    data: bytes


@dataclass
class _Channel:
    id: int
    topic: str
    message_encoding: str
    schema_id: int
    metadata: dict


class _Cursor:
    """Little-endian reads over a bytes-like object with bounds checks (IndexError)."""

    __slots__ = ("buf", "pos", "end")

    def __init__(self, buf, pos=0, end=None):
        self.buf, self.pos = buf, pos
        self.end = len(buf) if end is None else end

    def take(self, n):
        if n < 0 or self.pos + n > self.end:
            raise IndexError("record content too short")
        value = self.buf[self.pos:self.pos + n]
        self.pos += n
        return bytes(value)

    def u16(self):
        return _U16.unpack(self.take(2))[0]

    def u32(self):
        return _U32.unpack(self.take(4))[0]

    def u64(self):
        return _U64.unpack(self.take(8))[0]

    def string(self):
        return self.take(self.u32()).decode("utf-8")

    def bytes32(self):
        return self.take(self.u32())

    def string_map(self):
        size = self.u32()
        inner = _Cursor(self.take(size))
        result = {}
        while inner.pos < inner.end:
            key = inner.string()
            result[key] = inner.string()
        return result


def _parse_schema(content):
    c = _Cursor(content)
    return _Schema(id=c.u16(), name=c.string(), encoding=c.string(), data=c.bytes32())


def _parse_channel(content):
    c = _Cursor(content)
    channel_id, schema_id = c.u16(), c.u16()
    return _Channel(id=channel_id, schema_id=schema_id, topic=c.string(),
                    message_encoding=c.string(), metadata=c.string_map())


def _parse_metadata(content):
    c = _Cursor(content)
    return c.string(), c.string_map()


def _decompress(compression, data, size):
    """Decompressed chunk records; ValueError (with the reason) when that fails."""
    if compression == "":
        return data
    if compression == "zstd":
        import zstandard

        try:
            return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
        except zstandard.ZstdError:
            raise ValueError("zstd decompression failed") from None
    if compression == "lz4":
        import lz4.frame

        try:
            return lz4.frame.decompress(data)
        except RuntimeError:  # lz4.frame reports a damaged frame as RuntimeError
            raise ValueError("lz4 decompression failed") from None
    raise ValueError(f"unsupported chunk compression {compression!r}")


class _ChunkError(Exception):
    """A chunk that fails decompression, CRC or parsing (reason in args[0])."""


def _chunk_records(content, schemas, channels):
    """(start, end, [(channel_id, sequence, log, publish, data)]) of an intact chunk.

    Schemas and channels inside the chunk are added to ``schemas``/``channels`` only when the
    whole chunk is valid.
    """
    c = _Cursor(content)
    try:
        start, end, size, crc = _CHUNK_HEAD.unpack(c.take(_CHUNK_HEAD.size))
        compression = c.string()
        compressed = c.take(c.u64())
    except (IndexError, UnicodeDecodeError):
        raise _ChunkError("chunk header is damaged") from None
    try:
        data = _decompress(compression, compressed, size)
    except ValueError as error:
        raise _ChunkError(f"{error}") from None
    if len(data) != size:
        raise _ChunkError(f"decompressed to {len(data)} B instead of {size} B")
    if crc and zlib.crc32(data) != crc:
        raise _ChunkError("CRC mismatch")
    messages, new_schemas, new_channels = [], [], []
    pos, n = 0, len(data)
    try:
        while pos < n:
            opcode, length = _RECORD.unpack_from(data, pos)
            body = pos + 9
            stop = body + length
            if stop > n:
                raise _ChunkError(f"record at chunk byte {pos} overruns the chunk")
            if opcode == _MESSAGE:
                channel_id, sequence, log_time, publish_time = _MESSAGE_HEAD.unpack_from(
                    data, body)
                messages.append((channel_id, sequence, log_time, publish_time,
                                 data[body + _MESSAGE_HEAD.size:stop]))
            elif opcode == _SCHEMA:
                new_schemas.append(_parse_schema(data[body:stop]))
            elif opcode == _CHANNEL:
                new_channels.append(_parse_channel(data[body:stop]))
            pos = stop
    except (struct.error, IndexError, UnicodeDecodeError):
        raise _ChunkError(f"record at chunk byte {pos} is damaged") from None
    for schema in new_schemas:
        schemas[schema.id] = schema
    for channel in new_channels:
        channels[channel.id] = channel
    return start, end, messages


@dataclass
class _Summary:
    schemas: dict
    channels: dict
    chunk_offsets: list
    footer_offset: int


class _FileScan:
    """Scan one MCAP file; ``messages()`` yields (channel, schema, BagMessage parts)."""

    def __init__(self, path, problems, known_types):
        self.path = Path(path)
        self.name = str(self.path)
        self.problems = problems
        self.known_types = known_types  # topic -> type name, from metadata.yaml
        self.schemas: dict[int, _Schema] = {}
        self.channels: dict[int, _Channel] = {}
        self.backup: dict[int, dict] = {}  # channel records the writer repeated as metadata
        self.rebuilt: dict[int, _Schema] = {}
        self.unknown = Counter()
        self.no_schema = Counter()
        self.profile = None

    def problem(self, kind, message, offset=None):
        self.problems.append(Problem(self.name, kind, message, offset))

    # -- summary ---------------------------------------------------------------------------

    def _summary(self, data):
        n = len(data)
        if n < len(_MAGIC) * 2 + _FOOTER_SIZE or data[n - 8:] != _MAGIC:
            return None
        footer = n - 8 - _FOOTER_SIZE
        opcode, length = _RECORD.unpack_from(data, footer)
        if opcode != _FOOTER or length != 20:
            return None
        summary_start, summary_offset_start, crc = struct.unpack_from("<QQI", data, footer + 9)
        if summary_start == 0:
            return _Summary({}, {}, [], footer)
        if not 8 <= summary_start <= footer:
            self.problem("crc", f"footer at offset {footer} is damaged; summary ignored", footer)
            return None
        if crc and zlib.crc32(data[summary_start:footer + 25]) != crc:
            self.problem("crc", f"summary section at offset {summary_start} fails its CRC; "
                                "summary ignored", summary_start)
            return None
        summary = _Summary({}, {}, [], footer)
        pos = summary_start
        try:
            while pos < footer:
                opcode, length = _RECORD.unpack_from(data, pos)
                body, stop = pos + 9, pos + 9 + length
                if stop > footer:
                    break
                if opcode == _SCHEMA:
                    schema = _parse_schema(data[body:stop])
                    summary.schemas[schema.id] = schema
                elif opcode == _CHANNEL:
                    channel = _parse_channel(data[body:stop])
                    summary.channels[channel.id] = channel
                elif opcode == _CHUNK_INDEX:
                    summary.chunk_offsets.append(_U64.unpack_from(data, body + 16)[0])
                pos = stop
        except (struct.error, IndexError, UnicodeDecodeError):
            self.problem("bad_record", f"summary record at offset {pos} is damaged", pos)
        summary.chunk_offsets.sort()
        return summary

    # -- resynchronisation -------------------------------------------------------------------

    def _resync(self, data, after, summary, limit):
        if summary is not None and summary.chunk_offsets:
            for offset in summary.chunk_offsets:
                if offset > after:
                    return offset
            return None
        pos = after
        while True:
            pos = data.find(b"\x06", pos + 1, limit)
            if pos < 0:
                return None
            if pos + 9 + _CHUNK_HEAD.size > limit:
                return None
            length = _U64.unpack_from(data, pos + 1)[0]
            if pos + 9 + length > limit:
                continue
            start, end, size, crc = _CHUNK_HEAD.unpack_from(data, pos + 9)
            if crc == 0 or start > end or size > 1 << 34:
                continue
            try:
                _chunk_records(data[pos + 9:pos + 9 + length], {}, {})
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
                if opcode != _MESSAGE_INDEX or pos + 9 + length > limit:
                    break
                channel_id = _U16.unpack_from(data, pos + 9)[0]
                count = _U32.unpack_from(data, pos + 11)[0] // 16
                lost += count
                channel = self.channels.get(channel_id)
                topics.add(channel.topic if channel else f"channel {channel_id}")
                pos += 9 + length
        except struct.error:
            pass
        return lost, sorted(topics)

    def records(self):
        """Yield ``(channel_id, sequence, log_time, publish_time, data)`` of intact messages."""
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

    def _records(self, data):
        n = len(data)
        if n < 8 or data[:8] != _MAGIC:
            self.problem("not_mcap", "not an MCAP file (bad magic bytes)", 0)
            return
        summary = self._summary(data)
        if summary is not None:
            self.schemas.update(summary.schemas)
            self.channels.update(summary.channels)
        limit = summary.footer_offset if summary is not None else n
        pos, damaged, data_end = 8, False, None
        while pos < limit:
            if pos + 9 > limit:
                self._truncated(pos, limit, "a record header")
                return
            opcode, length = _RECORD.unpack_from(data, pos)
            stop = pos + 9 + length
            valid_opcode = 1 <= opcode <= 15 or opcode >= 0x80
            if not valid_opcode or stop > limit:
                target = self._resync(data, pos, summary, limit)
                if target is None and summary is None and valid_opcode:
                    # The record being written when the file ended (killed writer).
                    self._truncated(pos, limit, f"a {_NAMES.get(opcode, 'record')} record")
                    return
                damaged = True
                where = f"resumed at offset {target}" if target is not None else \
                    "nothing readable after it"
                self.problem("bad_record", f"damaged record framing at offset {pos} "
                                           f"(opcode {opcode}, length {length}); {where}", pos)
                if target is None:
                    return
                pos = target
                continue
            body = pos + 9
            if opcode == _CHUNK:
                try:
                    _, _, messages = _chunk_records(data[body:stop], self.schemas, self.channels)
                except _ChunkError as error:
                    damaged = True
                    self._corrupt_chunk(data, pos, stop, limit, str(error.args[0]))
                else:
                    yield from messages
            elif opcode == _MESSAGE:
                try:
                    channel_id, sequence, log_time, publish_time = _MESSAGE_HEAD.unpack_from(
                        data, body)
                    yield (channel_id, sequence, log_time, publish_time,
                           bytes(data[body + _MESSAGE_HEAD.size:stop]))
                except struct.error:
                    damaged = True
                    self.problem("bad_record", f"damaged message record at offset {pos}", pos)
            elif opcode in (_SCHEMA, _CHANNEL, _METADATA, _HEADER):
                try:
                    self._header_record(opcode, data[body:stop])
                except (IndexError, UnicodeDecodeError):
                    damaged = True
                    self.problem("bad_record",
                                 f"damaged {_NAMES[opcode]} record at offset {pos}", pos)
            elif opcode == _DATA_END:
                data_end = pos
                crc = _U32.unpack_from(data, body)[0] if length >= 4 else 0
                if crc and not damaged and zlib.crc32(data[:pos]) != crc:
                    self.problem("crc", f"data section fails its CRC (a record outside the "
                                        f"chunks before offset {pos} is damaged)", pos)
                break
            elif opcode == _FOOTER:
                break
            pos = stop
        if data_end is None and summary is None and pos >= limit:
            self.problem("truncated", f"file ends at offset {limit} without a summary or "
                                      "footer (not closed: the recorder was killed?); every "
                                      "complete chunk before it is read", limit)

    def _truncated(self, pos, limit, what):
        self.problem("truncated", f"file ends inside {what} at offset {pos} ({limit - pos} B "
                                  "of it present; not closed: the recorder was killed?); every "
                                  "complete chunk before it is read", pos)

    def _corrupt_chunk(self, data, pos, stop, limit, reason):
        try:
            start, end = struct.unpack_from("<QQ", data, pos + 9)
            times = f"log time {format_time(start)} to {format_time(end)}"
        except struct.error:
            times = "log time unknown"
        lost, topics = self._lost_in_chunk(data, stop, limit)
        what = (f"{lost} message(s) on {', '.join(topics)} lost" if topics
                else "its messages are lost")
        self.problem("corrupt_chunk", f"corrupt chunk at offset {pos} ({reason}; {times}): "
                                      f"{what}, the other chunks are read", pos)

    def _header_record(self, opcode, content):
        if opcode == _SCHEMA:
            schema = _parse_schema(content)
            self.schemas[schema.id] = schema
        elif opcode == _CHANNEL:
            channel = _parse_channel(content)
            self.channels[channel.id] = channel
        elif opcode == _METADATA:
            name, values = _parse_metadata(content)
            if name == _CHANNEL_RECORD_NAME and "channel_id" in values:
                self.backup[int(values["channel_id"])] = values
        elif opcode == _HEADER:
            c = _Cursor(content)
            self.profile = c.string()

    # -- resolution of channels and schemas ---------------------------------------------------

    def channel(self, channel_id):
        """The channel of an id (from the file or the writer's backup records), or None."""
        channel = self.channels.get(channel_id)
        if channel is None and channel_id in self.backup:
            values = self.backup[channel_id]
            channel = _Channel(id=channel_id, topic=values["topic"],
                               message_encoding=values.get("message_encoding", "cdr"),
                               schema_id=-channel_id, metadata={
                                   k: values[k] for k in ("offered_qos_profiles",
                                                          "topic_type_hash") if k in values})
            self.channels[channel_id] = channel
            self.schemas[-channel_id] = _Schema(
                id=-channel_id, name=values.get("schema_name", ""),
                encoding=values.get("schema_encoding", "ros2msg"),
                data=values.get("schema_data", "").encode("utf-8"))
        return channel

    def schema(self, channel):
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
            rebuilt = _Schema(id=channel.schema_id, name=backup["schema_name"],
                              encoding=backup.get("schema_encoding", "ros2msg"),
                              data=backup["schema_data"].encode("utf-8"))
            source = "the writer's channel record"
        elif type_name:
            try:
                text = full_definition(type_name)
                rebuilt = _Schema(id=channel.schema_id, name=normalize_type(type_name),
                                  encoding="ros2msg", data=text.encode("utf-8"))
                source = f"the installed {normalize_type(type_name)}"
            except MessageDefinitionError as error:
                reason = f"and {error.reason}"
        what = (f"schema id {channel.schema_id} of topic {channel.topic} is "
                f"{'empty' if schema is not None else 'missing'}")
        if rebuilt is not None:
            self.problem("schema_rebuilt", f"{what}; rebuilt from {source}")
        else:
            self.problem("missing_schema", f"{what} {reason}: its messages are not read")
        self.rebuilt[channel.id] = rebuilt
        return rebuilt


def bag_files(path):
    """The MCAP storage files of a bag, in order, and its metadata (or None).

    Parameters
    ----------
    path : str or os.PathLike
        A bag directory or one ``.mcap`` file.

    Returns
    -------
    tuple
        ``(list of pathlib.Path, BagMetadata or None, list of Problem)``.

    Raises
    ------
    BagError
        For a path that does not exist or holds no ``.mcap`` file.
    """
    path = Path(path)
    problems = []
    if path.is_file():
        return [path], None, problems
    if not path.is_dir():
        raise BagError(f"{path}: no such bag (directory or .mcap file)")
    metadata = None
    if (path / METADATA_FILE).exists():
        try:
            metadata = read_metadata(path)
        except MetadataError as error:
            problems.append(Problem(str(path), "metadata", f"{error}; scanning the directory"))
    else:
        problems.append(Problem(str(path), "metadata",
                                f"no {METADATA_FILE} (bag not closed?); scanning the directory"))

    def index(p):
        match = re.search(r"_(\d+)\.mcap$", p.name)
        return (int(match.group(1)) if match else 1 << 30, p.name)

    found = sorted(path.glob("*.mcap"), key=index)
    files = found
    if metadata is not None and metadata.files:
        listed = [path / f.path for f in metadata.files]
        missing = [p for p in listed if not p.exists()]
        for p in missing:
            problems.append(Problem(str(p), "metadata", f"listed in {METADATA_FILE} but missing"))
        extra = [p for p in found if p not in listed]
        files = [p for p in listed if p.exists()] + extra
    if not files:
        raise BagError(f"{path}: no .mcap storage file in the bag")
    return files, metadata, problems


class BagReader:
    """Topics, messages and problems of a rosbag2 MCAP bag.

    Parameters
    ----------
    path : str or os.PathLike
        A bag directory (``metadata.yaml`` + ``*.mcap``) or a single ``.mcap`` file.

    Attributes
    ----------
    files : list of pathlib.Path
    metadata : BagMetadata or None
        ``metadata.yaml`` as found (None when missing or unreadable).
    problems : list of Problem
        Filled while :meth:`messages` runs (and by :meth:`scan`).

    Raises
    ------
    BagError
        For a path without any storage file.
    """

    def __init__(self, path):
        self.path = Path(path)
        self.files, self.metadata, self._opening_problems = bag_files(self.path)
        self.problems = list(self._opening_problems)
        self._known_types = {t.name: t.type for t in (self.metadata.topics if self.metadata
                                                      else [])}
        self._metadata_topics = {t.name: t for t in (self.metadata.topics if self.metadata
                                                     else [])}
        self.topics: dict[str, TopicInfo] = {}
        self.schemas: dict[str, tuple] = {}  # topic -> (name, encoding, data bytes)
        self._scanned = False

    def messages(self, topics=None):
        """Yield every readable :class:`BagMessage`, file by file, in file order.

        Parameters
        ----------
        topics : collection of str, optional
            Only these topics.

        Notes
        -----
        Messages of a damaged chunk, of a channel without a usable schema or of an unknown
        channel are not yielded; each such problem is appended to :attr:`problems` once.
        """
        wanted = set(topics) if topics is not None else None
        self.problems[:] = self._opening_problems
        self.topics, self.schemas = {}, {}
        for path in self.files:
            scan = _FileScan(path, self.problems, self._known_types)
            resolved = {}
            unknown, no_schema = Counter(), Counter()
            for channel_id, sequence, log_time, publish_time, data in scan.records():
                entry = resolved.get(channel_id)
                if entry is None:
                    channel = scan.channel(channel_id)
                    if channel is None:
                        unknown[channel_id] += 1
                        continue
                    schema = scan.schema(channel)
                    entry = (channel, schema)
                    resolved[channel_id] = entry
                    if schema is not None:
                        self._note_topic(channel, schema)
                channel, schema = entry
                if schema is None:
                    no_schema[channel.topic] += 1
                    continue
                if wanted is not None and channel.topic not in wanted:
                    continue
                self.topics[channel.topic].message_count += 1
                yield BagMessage(channel.topic, schema.name, bytes(data), log_time, publish_time,
                                 sequence, str(path))
            for channel_id, count in sorted(unknown.items()):
                self.problems.append(Problem(str(path), "missing_channel",
                                             f"{count} message(s) on channel id {channel_id}, "
                                             "whose channel record is missing: not read"))
            if scan.profile not in (None, "ros2"):
                self.problems.append(Problem(str(path), "bad_record",
                                             f"MCAP profile {scan.profile!r}, not 'ros2'"))
        self._scanned = True

    def _note_topic(self, channel, schema):
        if channel.topic in self.topics:
            return
        from_meta = self._metadata_topics.get(channel.topic)
        qos = []
        text = channel.metadata.get("offered_qos_profiles", "")
        if text:
            import yaml

            try:
                qos = yaml.safe_load(text) or []
            except yaml.YAMLError:
                qos = []
        if not qos and from_meta is not None:
            qos = from_meta.offered_qos_profiles
        type_hash = channel.metadata.get("topic_type_hash", "") or (
            from_meta.type_description_hash if from_meta else "")
        self.topics[channel.topic] = TopicInfo(
            name=channel.topic, type=schema.name, serialization_format=channel.message_encoding,
            offered_qos_profiles=list(qos) if isinstance(qos, list) else [],
            type_description_hash=type_hash, message_count=0)
        self.schemas[channel.topic] = (schema.name, schema.encoding, bytes(schema.data))

    def scan(self):
        """Read the whole bag once (validating every chunk) and return :attr:`problems`."""
        if not self._scanned:
            for _ in self.messages():
                pass
        return self.problems

    def decoder(self, topic):
        """A function ``bytes -> decoded message`` for ``topic``, built from its schema text
        (``mcap_ros2``; no installed type needed). Call after :meth:`messages` met the topic."""
        from mcap.records import Schema
        from mcap_ros2.decoder import DecoderFactory

        name, encoding, data = self.schemas[topic]
        factory = DecoderFactory()
        return factory.decoder_for("cdr", Schema(id=1, name=name, encoding=encoding, data=data))


@dataclass
class RecoveryReport:
    """What :func:`recover_bag` wrote.

    Attributes
    ----------
    output : pathlib.Path
        The repaired bag directory.
    counts : dict of str to int
        Messages recovered per topic.
    problems : list of Problem
        What was found damaged or missing in the source.
    """

    output: Path
    counts: dict = field(default_factory=dict)
    problems: list = field(default_factory=list)

    @property
    def total(self):
        """Messages recovered."""
        return sum(self.counts.values())


def recover_bag(source, output, *, compression="zstd"):
    """Rewrite every readable message of ``source`` into a new, closed bag at ``output``.

    Parameters
    ----------
    source : str or os.PathLike
        A bag directory or ``.mcap`` file, possibly truncated (recorder killed) or damaged.
    output : str or os.PathLike
        The bag directory to create (must not exist, or be empty).
    compression : str, optional
        Chunk compression of the output.

    Returns
    -------
    RecoveryReport

    Raises
    ------
    BagError
        When ``source`` has no storage file.
    FileExistsError
        When ``output`` exists and is not empty.
    """
    from pneumo_twin.bag.writer import BagWriter

    reader = BagReader(source)
    writer = BagWriter(output, compression=compression)
    counts = Counter()
    current_file = None
    try:
        for message in reader.messages():
            if current_file is not None and message.file != current_file:
                writer.split()
            current_file = message.file
            try:
                topic_id = writer.topic_id(message.topic)
            except KeyError:
                info = reader.topics[message.topic]
                name, _, data = reader.schemas[message.topic]
                topic_id = writer.add_topic(
                    message.topic, name, definition=data.decode("utf-8"),
                    offered_qos_profiles=info.offered_qos_profiles or None,
                    type_hash=info.type_description_hash,
                    serialization_format=info.serialization_format)
            writer.write(topic_id, message.data, message.log_time, message.publish_time,
                         message.sequence)
            counts[message.topic] += 1
    finally:
        writer.close()
    return RecoveryReport(output=Path(output), counts=dict(counts), problems=reader.problems)
