"""Read rosbag2 MCAP bags defensively: validate every chunk, report damage, say what was lost.

The reader walks each MCAP file record by record (:mod:`pneumo_twin.bag._mcap_scan`, on the
installed ``mcap`` parsers; the summary-less path, so it also reads a file that was never
closed), checks the CRC of every chunk and of the data section, and yields only messages from
intact chunks: a damaged chunk is reported (file, offset, log-time range, the topics and
message counts its index names) and skipped as a whole, never read back as wrong numbers.
Framing damage (a broken record length, damaged magic bytes) is skipped by resynchronising on
the next chunk. A file that ends without a footer (the recorder was killed) is read up to its
last complete record. A channel whose schema is missing is decoded with the definition of the
installed type when ``metadata.yaml`` (or the writer's channel records) names the type.

Each problem is one :class:`Problem` line; nothing raises for a damaged file. A problem that
loses data carries the log times of the intact messages around the loss
(:attr:`Problem.lost_after_ns`, :attr:`Problem.lost_before_ns`), so that a consumer (the cycle
report) can refuse results that span it.

Offers
------
Problem
    One line describing one problem (file, offset, what was lost, when).
BagMessage
    A serialised message with its topic, type and times [ns since the UNIX epoch].
BagSummary
    Topics and problems of a whole bag (:meth:`BagReader.scan`).
BagReader
    Topics, messages and problems of a bag directory (or a single ``.mcap`` file).
bag_files
    The storage files of a bag, in order.
format_time
    ``ns since the UNIX epoch`` -> ISO 8601 UTC text.
BagError
    A bag that cannot be opened at all.

Recovery (:func:`~pneumo_twin.bag.recover.recover_bag`) lives in :mod:`pneumo_twin.bag.recover`.
"""

from __future__ import annotations

import dataclasses
import re
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

from mcap.records import Message

from pneumo_twin.bag._mcap_scan import FileScan, Lost, format_time
from pneumo_twin.bag.metadata import METADATA_FILE, MetadataError, TopicInfo, read_metadata
from pneumo_twin.bag.msgdef import MessageDefinitionError, full_definition, normalize_type

__all__ = ["Problem", "BagMessage", "BagSummary", "BagReader", "bag_files", "format_time",
           "BagError", "DATA_LOSS_KINDS"]

DATA_LOSS_KINDS = ("corrupt_chunk", "bad_record", "truncated", "missing_channel",
                   "missing_schema")
"""Problem kinds that lose messages."""


class BagError(ValueError):
    """A bag that cannot be opened at all (no such path, no storage file)."""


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
    lost : bool
        Messages were lost at this point of the file.
    lost_after_ns, lost_before_ns : int or None
        Log times of the last intact message before the loss and of the first one after it
        [ns since the UNIX epoch]; None: the loss reaches the start or the end of the bag.
    lost_messages : int or None
        Messages lost, when the file says (a damaged chunk's message index) [-].
    """

    file: str
    kind: str
    message: str
    offset: int | None = None
    lost: bool = False
    lost_after_ns: int | None = None
    lost_before_ns: int | None = None
    lost_messages: int | None = None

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


@dataclass(frozen=True)
class BagSummary:
    """What a whole bag holds, read once with every chunk checked (:meth:`BagReader.scan`).

    Attributes
    ----------
    topics : dict of str to TopicInfo
        Readable messages per topic (``message_count``).
    problems : list of Problem
    message_count : int
        Readable messages [-].
    start_ns, end_ns : int or None
        Earliest and latest log time [ns since the UNIX epoch].
    """

    topics: dict
    problems: list
    message_count: int
    start_ns: int | None
    end_ns: int | None

    @property
    def damaged(self):
        """Whether any problem other than a rebuilt schema was found."""
        return any(p.kind != "schema_rebuilt" for p in self.problems)

    @property
    def losses(self):
        """The problems that lost messages, with their log-time windows."""
        return [p for p in self.problems if p.lost]


def _make_problem(file, kind, message, offset=None, lost_messages=None):
    return Problem(file, kind, message, offset, lost_messages=lost_messages)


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
                                f"no {METADATA_FILE}: the bag was not closed (its recorder or "
                                "launcher was killed?); scanning the directory; `pneumo-twin bag "
                                "recover` writes a closed copy"))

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
        Filled while :meth:`messages` runs, or at once by :meth:`scan`.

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
        self._totals = (0, None, None)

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
        pending, last_log = [], None
        first, last, count = None, None, 0
        for path in self.files:
            scan = FileScan(path, self.problems, self._known_types, _make_problem)
            file_name = str(path)
            resolved = {}
            unknown = Counter()
            for record in scan.records():
                if record.__class__ is not Message:
                    if isinstance(record, Lost):
                        problem = dataclasses.replace(self.problems[record.index], lost=True,
                                                      lost_after_ns=last_log)
                        self.problems[record.index] = problem
                        if not record.open_ended:
                            pending.append(record.index)
                    continue
                log_time = record.log_time
                last_log = log_time
                if pending:
                    for index in pending:
                        self.problems[index] = dataclasses.replace(self.problems[index],
                                                                   lost_before_ns=log_time)
                    pending.clear()
                entry = resolved.get(record.channel_id)
                if entry is None:
                    channel = scan.channel(record.channel_id)
                    if channel is None:
                        unknown[record.channel_id] += 1
                        continue
                    schema = scan.schema(channel, full_definition, normalize_type,
                                         MessageDefinitionError)
                    entry = (channel, schema)
                    resolved[record.channel_id] = entry
                    if schema is not None:
                        self._note_topic(channel, schema)
                channel, schema = entry
                if schema is None:
                    continue
                if wanted is not None and channel.topic not in wanted:
                    continue
                self.topics[channel.topic].message_count += 1
                count += 1
                if first is None or log_time < first:
                    first = log_time
                if last is None or log_time > last:
                    last = log_time
                yield BagMessage(channel.topic, schema.name, record.data, log_time,
                                 record.publish_time, record.sequence, file_name)
            for channel_id, lost in sorted(unknown.items()):
                self.problems.append(Problem(str(path), "missing_channel",
                                             f"{lost} message(s) on channel id {channel_id}, "
                                             "whose channel record is missing: not read"))
            if scan.profile not in (None, "ros2"):
                self.problems.append(Problem(str(path), "bad_record",
                                             f"MCAP profile {scan.profile!r}, not 'ros2'"))
        self._scanned = True
        self._totals = (count, first, last)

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
        """Read the whole bag once (validating every chunk): its topics and problems.

        Usable before any iteration, like rosbag2's ``get_all_topics_and_types``; afterwards
        :attr:`topics`, :attr:`problems` and :meth:`decoder` are valid for every topic.

        Returns
        -------
        BagSummary
        """
        if not self._scanned:
            for _ in self.messages():
                pass
        count, first, last = self._totals
        return BagSummary(topics=dict(self.topics), problems=list(self.problems),
                          message_count=count, start_ns=first, end_ns=last)

    def decoder(self, topic):
        """A function ``bytes -> decoded message`` for ``topic``, built from its schema text
        (``mcap_ros2``; no installed type needed). Valid after :meth:`scan`, or once
        :meth:`messages` met the topic.

        Raises
        ------
        BagError
            When the schema text cannot be turned into a decoder (a damaged schema).
        """
        from mcap.records import Schema
        from mcap_ros2.decoder import DecoderFactory

        from mcap.exceptions import McapError

        name, encoding, data = self.schemas[topic]
        factory = DecoderFactory()
        try:
            decoder = factory.decoder_for("cdr", Schema(id=1, name=name, encoding=encoding,
                                                         data=data))
        except (McapError, ValueError, KeyError, IndexError, TypeError, UnicodeDecodeError) \
                as error:
            raise BagError(f"{self.path}: topic {topic}: its schema {name!r} cannot be "
                           f"decoded ({type(error).__name__})") from None
        if decoder is None:
            raise BagError(f"{self.path}: topic {topic}: no decoder for schema encoding "
                           f"{encoding!r}")
        return decoder


