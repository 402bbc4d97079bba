"""Write a rosbag2-style MCAP bag directory from serialised messages (no rclpy needed).

The bag is a directory ``<bag>/`` with ``<bag>_0.mcap`` (then ``<bag>_1.mcap``, ... when a size
or duration limit splits it) and a rosbag2 format-9 ``metadata.yaml``, so ``ros2 bag info`` and
``ros2 bag play`` on a ROS 2 install, Foxglove and the ``rosbags`` library open it.

Each MCAP file has the ``ros2`` profile, one ``ros2msg`` schema per type carrying the type's full
definition (:func:`~pneumo_twin.bag.msgdef.full_definition`), one ``cdr`` channel per topic with
the rosbag2 channel metadata (``offered_qos_profiles``, ``topic_type_hash``), messages in
compressed chunks (zstd, or lz4 when zstandard is missing) with CRCs over every chunk and over
the data section, the summary (schemas, channels, statistics, chunk and message indexes) and a
``rosbag2`` metadata record as rosbag2 writes it.

Timestamps
----------
Every time is an integer in nanoseconds since the UNIX epoch. ``log_time`` is the time the
message was received (the recorder's ``time.time_ns()`` on arrival); ``publish_time`` is the
message's ``header.stamp`` when its type starts with a ``std_msgs/Header`` (the stamp as the
publisher set it: model time for the twin's nodes), otherwise the receive time.

Nothing lost
------------
A chunk is closed and handed to the operating system (optionally fsync'ed) when it reaches
``chunk_size`` bytes and, whatever its size, at the latest ``flush_period`` seconds after its
first message arrived, checked on every write and on :meth:`BagWriter.flush_if_due`, which the
owner calls periodically (the recorder node every ``flush_period / 10``). After a crash or a
SIGKILL every message older than the last flush is in the file;
:func:`pneumo_twin.bag.reader.recover_bag` reads it back.

Offers
------
BagWriter
    Topics in, messages in, a closed bag out (also a context manager).
write_bag
    Write a whole bag from an iterable of messages in one call.
bag_file_name
    ``<bag>_<index>.mcap``.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path

from mcap.writer import CompressionType, IndexType, Writer

from pneumo_twin.bag.metadata import (BagMetadata, FileInfo, TopicInfo, qos_dict,
                                      write_metadata)
from pneumo_twin.bag.msgdef import (full_definition, has_leading_header, normalize_type,
                                    type_description_hash)

__all__ = ["BagWriter", "write_bag", "bag_file_name", "DEFAULT_CHUNK_SIZE",
           "CHANNEL_RECORD_NAME"]

DEFAULT_CHUNK_SIZE = 1024 * 1024
"""Uncompressed bytes after which a chunk is closed regardless of its age [B]."""

CHANNEL_RECORD_NAME = "pneumo_twin.channel"
"""Name of the MCAP metadata records that repeat each channel and its schema outside the
chunks, so a bag whose first chunk is damaged (and that has no summary) still decodes."""

_LIBRARY = "pneumo_twin.bag"


def bag_file_name(bag_dir, index):
    """``<bag>_<index>.mcap`` for the bag directory ``bag_dir`` (rosbag2's naming)."""
    return f"{Path(bag_dir).name}_{int(index)}.mcap"


def _compression(name):
    if name in (None, "", "none"):
        return CompressionType.NONE
    if name == "zstd":
        try:
            import zstandard  # noqa: F401
            return CompressionType.ZSTD
        except ImportError:
            name = "lz4"
    if name == "lz4":
        try:
            import lz4.frame  # noqa: F401
            return CompressionType.LZ4
        except ImportError:
            return CompressionType.NONE
    raise ValueError(f"compression = {name!r}: must be zstd, lz4 or none")


@dataclass
class _Topic:
    info: TopicInfo
    definition: str
    has_header: bool
    first_time: int = 0
    last_time: int = 0


@dataclass
class _File:
    path: Path
    writer: Writer
    stream: object
    channel_ids: list = field(default_factory=list)
    start: int = 0
    end: int = 0
    count: int = 0
    opened_mono: int = 0


class BagWriter:
    """A rosbag2-style MCAP bag being written.

    Parameters
    ----------
    path : str or os.PathLike
        The bag directory to create (it must not exist, or be empty).
    compression : {"zstd", "lz4", "none"}, optional
        Chunk compression; zstd falls back to lz4, lz4 to none, when the module is missing.
    chunk_size : int, optional
        Uncompressed chunk size that closes a chunk [B].
    flush_period : float, optional
        Longest time a received message stays in memory before its chunk is written [s],
        in (0, 1].
    max_file_size_bytes : int, optional
        Start a new ``_N.mcap`` file once the current one reaches this size [B] (0: never).
        Checked at chunk boundaries, so a file exceeds it by at most one chunk.
    max_file_duration_s : float, optional
        Start a new file once the current one spans this much receive time [s] (0: never).
    fsync : bool, optional
        ``os.fsync`` after each flushed chunk (survives a power loss, costs a disk sync).
    clock : callable, optional
        Monotonic clock [ns] for the flush deadline (default ``time.monotonic_ns``).

    Raises
    ------
    FileExistsError
        When ``path`` exists and is not an empty directory.
    ValueError
        For a limit out of range.
    """

    def __init__(self, path, *, compression="zstd", chunk_size=DEFAULT_CHUNK_SIZE,
                 flush_period=1.0, max_file_size_bytes=0, max_file_duration_s=0.0, fsync=False,
                 clock=time.monotonic_ns):
        if not 0.0 < float(flush_period) <= 1.0:
            raise ValueError(f"flush_period = {flush_period!r}: must be in (0, 1] s")
        if int(chunk_size) < 1024:
            raise ValueError(f"chunk_size = {chunk_size!r}: must be >= 1024 B")
        if int(max_file_size_bytes) < 0:
            raise ValueError(f"max_file_size_bytes = {max_file_size_bytes!r}: must be >= 0 B")
        if float(max_file_duration_s) < 0:
            raise ValueError(f"max_file_duration_s = {max_file_duration_s!r}: must be >= 0 s")
        self._compression = _compression(compression)
        self._dir = Path(path)
        if self._dir.exists() and (not self._dir.is_dir() or any(self._dir.iterdir())):
            raise FileExistsError(f"{self._dir}: exists and is not an empty directory")
        self._dir.mkdir(parents=True, exist_ok=True)
        self._chunk_size = int(chunk_size)
        self._flush_period_ns = int(float(flush_period) * 1e9)
        self._max_size = int(max_file_size_bytes)
        self._max_duration_ns = int(float(max_file_duration_s) * 1e9)
        self._fsync = bool(fsync)
        self._clock = clock
        self._topics: list[_Topic] = []
        self._by_name: dict[str, int] = {}
        self._closed_files: list[FileInfo] = []
        self._file: _File | None = None
        self._open_since: int | None = None  # clock time of the oldest unflushed message
        self._bytes_since_check = 0
        self._metadata: BagMetadata | None = None
        self._open_file()

    # -- properties ----------------------------------------------------------------------

    @property
    def path(self):
        """The bag directory (:class:`pathlib.Path`)."""
        return self._dir

    @property
    def file_paths(self):
        """The storage files written so far, the open one last."""
        paths = [self._dir / f.path for f in self._closed_files]
        if self._file is not None:
            paths.append(self._file.path)
        return paths

    @property
    def message_counts(self):
        """Messages written per topic name."""
        return {t.info.name: t.info.message_count for t in self._topics}

    @property
    def compression(self):
        """``"zstd"``, ``"lz4"`` or ``""`` (none), as actually used."""
        return {CompressionType.ZSTD: "zstd", CompressionType.LZ4: "lz4"}.get(
            self._compression, "")

    def topic_id(self, name):
        """The id :meth:`add_topic` returned for topic ``name`` (KeyError if none)."""
        return self._by_name[name]

    def has_header(self, topic_id):
        """Whether the topic's type starts with a ``std_msgs/Header``."""
        return self._topics[topic_id].has_header

    # -- topics and messages ---------------------------------------------------------------

    def add_topic(self, name, type_name, *, definition=None, offered_qos_profiles=None,
                  type_hash=None, serialization_format="cdr"):
        """Register a topic; returns its id for :meth:`write`.

        Parameters
        ----------
        name : str
            Topic name.
        type_name : str
            ``pkg/msg/Type``.
        definition : str, optional
            Full ``ros2msg`` definition; default: built from the installed ``.msg`` files.
        offered_qos_profiles : list of dict, optional
            :func:`~pneumo_twin.bag.metadata.qos_dict` of each publisher; default one reliable,
            volatile, keep-last-1000 profile.
        type_hash : str, optional
            ``RIHS01_...``; default the installed type's.
        serialization_format : str, optional
            ``"cdr"``.

        Raises
        ------
        MessageDefinitionError
            When no ``definition`` is given and the type is not installed.
        ValueError
            When ``name`` is already registered with another type.
        """
        type_name = normalize_type(type_name)
        if name in self._by_name:
            existing = self._topics[self._by_name[name]]
            if existing.info.type != type_name:
                raise ValueError(f"topic {name}: already registered as {existing.info.type}, "
                                 f"not {type_name}")
            return self._by_name[name]
        if definition is None:
            definition = full_definition(type_name)
        if type_hash is None:
            type_hash = type_description_hash(type_name)
        qos = list(offered_qos_profiles) if offered_qos_profiles else [qos_dict()]
        topic = _Topic(info=TopicInfo(name=name, type=type_name,
                                      serialization_format=serialization_format,
                                      offered_qos_profiles=qos, type_description_hash=type_hash),
                       definition=definition, has_header=has_leading_header(definition))
        self._topics.append(topic)
        topic_id = len(self._topics) - 1
        self._by_name[name] = topic_id
        self._register(self._file, topic)
        return topic_id

    def write(self, topic_id, data, log_time, publish_time=None, sequence=0):
        """Append one serialised message.

        Parameters
        ----------
        topic_id : int
            From :meth:`add_topic`.
        data : bytes
            The CDR-serialised message (as ``rclpy.serialization.serialize_message`` or a raw
            subscription gives it).
        log_time : int
            Receive time [ns since the UNIX epoch].
        publish_time : int, optional
            Header stamp [ns] (default ``log_time``).
        sequence : int, optional
            Publisher sequence number (0 when unknown).
        """
        file = self._file
        if publish_time is None or publish_time < 0:
            publish_time = log_time
        file.writer.add_message(file.channel_ids[topic_id], log_time, data, publish_time,
                                sequence)
        topic = self._topics[topic_id]
        info = topic.info
        if info.message_count == 0:
            topic.first_time = log_time
        info.message_count += 1
        topic.last_time = log_time
        if file.count == 0:
            file.start = log_time
            file.end = log_time
        elif log_time > file.end:
            file.end = log_time
        elif log_time < file.start:
            file.start = log_time
        file.count += 1
        now = self._clock()
        if self._open_since is None:
            self._open_since = now
        elif now - self._open_since >= self._flush_period_ns:
            self.flush()
            return
        self._bytes_since_check += len(data) + 32
        if self._bytes_since_check >= self._chunk_size:
            self._bytes_since_check = 0
            self._maybe_split()

    def flush(self):
        """Close the open chunk, write it and its message indexes, flush the file to the OS.

        The one place where a chunk boundary is forced (``mcap.writer.Writer.flush``, which
        finalises the chunk in progress). Afterwards every message written so far survives a
        crash of this process; with ``fsync=True`` also a crash of the machine. A no-op
        without unflushed messages. May start a new file when a split limit is reached.
        """
        file = self._file
        if file is None:
            return
        if self._open_since is not None:
            file.writer.flush()
            if self._fsync:
                os.fsync(file.stream.fileno())
            self._open_since = None
        self._bytes_since_check = 0
        self._maybe_split()

    def split(self):
        """Close the current storage file and continue in the next ``_N.mcap`` (a no-op while
        the current file holds no message)."""
        if self._file is not None and self._file.count:
            self._split()

    def flush_if_due(self, now=None):
        """:meth:`flush` when the oldest unflushed message is older than ``flush_period``,
        less 10 % so that a caller ticking every ``flush_period / 10`` keeps the bound.

        Parameters
        ----------
        now : int, optional
            Monotonic time [ns] (default the writer's clock).

        Returns
        -------
        bool
            True when a chunk was flushed.
        """
        if self._open_since is None or self._file is None:
            return False
        now = self._clock() if now is None else now
        if now - self._open_since >= 0.9 * self._flush_period_ns:
            self.flush()
            return True
        return False

    def close(self):
        """Finish the open file (summary, footer) and write ``metadata.yaml``.

        Returns
        -------
        BagMetadata
            What was written. Closing twice returns the same metadata.
        """
        if self._file is not None:
            self._finish_file()
            self._metadata = self._build_metadata()
            write_metadata(self._dir, self._metadata)
        return self._metadata

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    # -- internals -------------------------------------------------------------------------

    def _open_file(self):
        index = len(self._closed_files)
        path = self._dir / bag_file_name(self._dir, index)
        stream = open(path, "wb")
        writer = Writer(stream, chunk_size=self._chunk_size, compression=self._compression,
                        index_types=IndexType.ALL, enable_crcs=True, enable_data_crcs=True)
        writer.start(profile="ros2", library=_LIBRARY)
        self._file = _File(path=path, writer=writer, stream=stream, opened_mono=self._clock())
        for topic in self._topics:
            self._register(self._file, topic)
        stream.flush()

    def _register(self, file, topic):
        info = topic.info
        schema_id = file.writer.register_schema(name=info.type, encoding="ros2msg",
                                                data=topic.definition.encode("utf-8"))
        channel_metadata = {"offered_qos_profiles": _qos_yaml(info.offered_qos_profiles),
                            "topic_type_hash": info.type_description_hash}
        channel_id = file.writer.register_channel(topic=info.name,
                                                  message_encoding=info.serialization_format,
                                                  schema_id=schema_id,
                                                  metadata=channel_metadata)
        file.channel_ids.append(channel_id)
        file.writer.add_metadata(CHANNEL_RECORD_NAME, {
            "channel_id": str(channel_id), "topic": info.name,
            "message_encoding": info.serialization_format, "schema_name": info.type,
            "schema_encoding": "ros2msg", "schema_data": topic.definition,
            **channel_metadata})

    def _file_bytes(self):
        file = self._file
        return file.stream.tell()

    def _maybe_split(self):
        file = self._file
        if file is None or file.count == 0:
            return
        if self._max_size and self._file_bytes() >= self._max_size:
            self._split()
        elif self._max_duration_ns and file.end - file.start >= self._max_duration_ns:
            self._split()

    def _split(self):
        self._finish_file()
        self._open_file()
        write_metadata(self._dir, self._build_metadata())

    def _finish_file(self):
        file = self._file
        self._file = None
        self._open_since = None
        metadata = self._build_metadata(current=file)
        file.writer.add_metadata("rosbag2", {
            "serialized_metadata": metadata.to_yaml(top_level=False).strip(),
            "ROS_DISTRO": metadata.ros_distro})
        file.writer.finish()
        file.stream.flush()
        if self._fsync:
            os.fsync(file.stream.fileno())
        file.stream.close()
        self._closed_files.append(FileInfo(path=file.path.name, starting_time=file.start,
                                           duration=file.end - file.start,
                                           message_count=file.count))

    def _build_metadata(self, current=None):
        files = list(self._closed_files)
        if current is not None:
            files.append(FileInfo(path=current.path.name, starting_time=current.start,
                                  duration=current.end - current.start,
                                  message_count=current.count))
        topics = [TopicInfo(**vars(t.info)) for t in self._topics]
        return BagMetadata(topics=topics, files=files)


def _qos_yaml(profiles):
    import yaml

    return yaml.safe_dump(list(profiles), sort_keys=False, default_flow_style=False).strip()


def write_bag(path, topics, messages, **options):
    """Write a whole bag in one call.

    Parameters
    ----------
    path : str or os.PathLike
        The bag directory to create.
    topics : iterable of tuple
        ``(name, type_name)`` or ``(name, type_name, offered_qos_profiles)``.
    messages : iterable of tuple
        ``(topic_name, data, log_time)`` or ``(topic_name, data, log_time, publish_time)``;
        ``data`` CDR bytes, times [ns since the UNIX epoch]. ``publish_time`` defaults to the
        header stamp for types with a header, else ``log_time``.
    **options
        Passed to :class:`BagWriter`.

    Returns
    -------
    BagMetadata
    """
    from pneumo_twin.bag.msgdef import header_stamp_ns

    with BagWriter(path, **options) as writer:
        for entry in topics:
            name, type_name, *rest = entry
            writer.add_topic(name, type_name, offered_qos_profiles=rest[0] if rest else None)
        for entry in messages:
            name, data, log_time, *rest = entry
            topic_id = writer.topic_id(name)
            publish_time = rest[0] if rest else None
            if publish_time is None and writer.has_header(topic_id):
                publish_time = header_stamp_ns(data)
            writer.write(topic_id, data, log_time, publish_time)
        return writer.close()
