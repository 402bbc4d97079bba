"""rosbag2 ``metadata.yaml`` (format version 9, Jazzy) of a bag directory.

A rosbag2 bag is a directory ``<bag>/`` holding its storage files ``<bag>_0.mcap``,
``<bag>_1.mcap``, ... and ``metadata.yaml``, which ``ros2 bag info/play`` and the ``rosbags``
library read first. All times are integers in nanoseconds; ``starting_time`` is the earliest
message ``log_time`` (receive time, nanoseconds since the UNIX epoch) and ``duration`` the span
to the latest one.

Offers
------
METADATA_FILE, FORMAT_VERSION
    ``"metadata.yaml"`` and ``9``.
qos_dict
    One offered QoS profile as rosbag2 v9 writes it (names in lower case, times as sec/nsec).
qos_dict_from_profile
    The same from any object shaped like ``rclpy.qos.QoSProfile``.
TopicInfo, FileInfo, BagMetadata
    What a bag holds, per topic and per file; ``BagMetadata.to_yaml`` / ``from_yaml``.
write_metadata, read_metadata
    ``<bag>/metadata.yaml`` to and from a :class:`BagMetadata` (written atomically).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import yaml

__all__ = ["METADATA_FILE", "FORMAT_VERSION", "INFINITE_NS", "qos_dict", "qos_dict_from_profile",
           "TopicInfo", "FileInfo", "BagMetadata", "MetadataError", "write_metadata",
           "read_metadata"]

METADATA_FILE = "metadata.yaml"
FORMAT_VERSION = 9
INFINITE_NS = 2**63 - 1
"""rmw's infinite duration (deadline, lifespan, lease) [ns]: written as 9223372036 s 854775807
ns."""

_HISTORY = {0: "system_default", 1: "keep_last", 2: "keep_all", 3: "unknown"}
_RELIABILITY = {0: "system_default", 1: "reliable", 2: "best_effort", 3: "unknown",
                4: "best_available"}
_DURABILITY = {0: "system_default", 1: "transient_local", 2: "volatile", 3: "unknown",
               4: "best_available"}
_LIVELINESS = {0: "system_default", 1: "automatic", 3: "manual_by_topic", 4: "unknown",
               5: "best_available"}


class MetadataError(ValueError):
    """A ``metadata.yaml`` that cannot be read (names the file and the problem)."""


def _time(ns):
    ns = int(ns)
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def qos_dict(history="keep_last", depth=1000, reliability="reliable", durability="volatile",
             deadline_ns=INFINITE_NS, lifespan_ns=INFINITE_NS, liveliness="automatic",
             liveliness_lease_duration_ns=INFINITE_NS, avoid_ros_namespace_conventions=False):
    """One QoS profile in rosbag2 v9 ``offered_qos_profiles`` form.

    Parameters
    ----------
    history, reliability, durability, liveliness : str
        Policy names in lower case (``keep_last``, ``reliable``, ``transient_local``, ...).
    depth : int
        History depth [messages].
    deadline_ns, lifespan_ns, liveliness_lease_duration_ns : int
        Durations [ns]; :data:`INFINITE_NS` for none.
    avoid_ros_namespace_conventions : bool

    Returns
    -------
    dict
    """
    return {"history": history, "depth": int(depth), "reliability": reliability,
            "durability": durability, "deadline": _time(deadline_ns),
            "lifespan": _time(lifespan_ns), "liveliness": liveliness,
            "liveliness_lease_duration": _time(liveliness_lease_duration_ns),
            "avoid_ros_namespace_conventions": bool(avoid_ros_namespace_conventions)}


def _duration_ns(value):
    if value is None:
        return INFINITE_NS
    ns = getattr(value, "nanoseconds", value)
    ns = int(ns)
    return INFINITE_NS if ns <= 0 or ns >= INFINITE_NS else ns


def qos_dict_from_profile(profile):
    """:func:`qos_dict` of an ``rclpy.qos.QoSProfile`` (duck-typed: no rclpy import here).

    A zero duration (rmw's "unspecified") is written as infinite, as rosbag2 does.
    """
    def name(table, policy):
        return table.get(int(getattr(policy, "value", policy)), "unknown")

    return qos_dict(history=name(_HISTORY, profile.history), depth=int(profile.depth),
                    reliability=name(_RELIABILITY, profile.reliability),
                    durability=name(_DURABILITY, profile.durability),
                    deadline_ns=_duration_ns(profile.deadline),
                    lifespan_ns=_duration_ns(profile.lifespan),
                    liveliness=name(_LIVELINESS, profile.liveliness),
                    liveliness_lease_duration_ns=_duration_ns(profile.liveliness_lease_duration),
                    avoid_ros_namespace_conventions=bool(
                        getattr(profile, "avoid_ros_namespace_conventions", False)))


@dataclass
class TopicInfo:
    """One topic of a bag.

    Attributes
    ----------
    name : str
        Topic name, e.g. ``/m1/unit_a/supply_draw``.
    type : str
        ``pkg/msg/Type``.
    serialization_format : str
        ``"cdr"``.
    offered_qos_profiles : list of dict
        The QoS of the publishers seen when recording (:func:`qos_dict`).
    type_description_hash : str
        ``RIHS01_...`` or ``""`` when unknown.
    message_count : int
        Messages of the topic in the bag.
    """

    name: str
    type: str
    serialization_format: str = "cdr"
    offered_qos_profiles: list = field(default_factory=list)
    type_description_hash: str = ""
    message_count: int = 0

    def to_dict(self):
        return {"topic_metadata": {"name": self.name, "type": self.type,
                                   "serialization_format": self.serialization_format,
                                   "offered_qos_profiles": list(self.offered_qos_profiles),
                                   "type_description_hash": self.type_description_hash},
                "message_count": int(self.message_count)}


@dataclass
class FileInfo:
    """One storage file of a bag.

    Attributes
    ----------
    path : str
        Relative to the bag directory.
    starting_time : int
        Earliest message log time [ns since the UNIX epoch] (0 for an empty file).
    duration : int
        Latest minus earliest log time [ns].
    message_count : int
    """

    path: str
    starting_time: int = 0
    duration: int = 0
    message_count: int = 0

    def to_dict(self):
        return {"path": self.path,
                "starting_time": {"nanoseconds_since_epoch": int(self.starting_time)},
                "duration": {"nanoseconds": int(self.duration)},
                "message_count": int(self.message_count)}


@dataclass
class BagMetadata:
    """The content of ``metadata.yaml``.

    Attributes
    ----------
    topics : list of TopicInfo
    files : list of FileInfo
    storage_identifier : str
        ``"mcap"``.
    version : int
        rosbag2 bag format version (9 for Jazzy).
    ros_distro : str
    custom_data : dict of str to str
    """

    topics: list = field(default_factory=list)
    files: list = field(default_factory=list)
    storage_identifier: str = "mcap"
    version: int = FORMAT_VERSION
    ros_distro: str = "jazzy"
    custom_data: dict = field(default_factory=dict)

    @property
    def message_count(self):
        """Messages in the bag (sum over the files)."""
        return sum(f.message_count for f in self.files)

    @property
    def starting_time(self):
        """Earliest message log time [ns since the UNIX epoch] (0 for an empty bag)."""
        starts = [f.starting_time for f in self.files if f.message_count]
        return min(starts) if starts else 0

    @property
    def duration(self):
        """Latest minus earliest message log time [ns]."""
        spans = [(f.starting_time, f.starting_time + f.duration) for f in self.files
                 if f.message_count]
        if not spans:
            return 0
        return max(end for _, end in spans) - min(start for start, _ in spans)

    def to_dict(self):
        """The ``rosbag2_bagfile_information`` mapping."""
        return {"version": int(self.version), "storage_identifier": self.storage_identifier,
                "duration": {"nanoseconds": int(self.duration)},
                "starting_time": {"nanoseconds_since_epoch": int(self.starting_time)},
                "message_count": int(self.message_count),
                "topics_with_message_count": [t.to_dict() for t in self.topics],
                "compression_format": "", "compression_mode": "",
                "relative_file_paths": [f.path for f in self.files],
                "files": [f.to_dict() for f in self.files],
                "custom_data": dict(self.custom_data) or None,
                "ros_distro": self.ros_distro}

    def to_yaml(self, *, top_level=True):
        """YAML text; ``top_level=False`` omits the ``rosbag2_bagfile_information`` key (the
        form rosbag2 stores in an MCAP file's ``rosbag2`` metadata record)."""
        content = {"rosbag2_bagfile_information": self.to_dict()} if top_level else self.to_dict()
        return yaml.safe_dump(content, sort_keys=False, default_flow_style=False)

    @classmethod
    def from_yaml(cls, text, source="metadata.yaml"):
        """Parse a rosbag2 ``metadata.yaml`` (format versions 4 to 9).

        Raises
        ------
        MetadataError
            Naming ``source`` and the missing or bad key.
        """
        from pneumo_twin.config import parse_yaml
        from pneumo_twin.errors import ConfigError

        try:
            content = parse_yaml(text, source)
        except ConfigError as error:
            raise MetadataError(str(error).replace(f"{source}: invalid YAML", f"{source}: not "
                                                                             "valid YAML", 1)) \
                from None
        if isinstance(content, dict) and "rosbag2_bagfile_information" in content:
            content = content["rosbag2_bagfile_information"]
        if not isinstance(content, dict):
            raise MetadataError(f"{source}: no rosbag2_bagfile_information mapping")
        try:
            topics = []
            for entry in content.get("topics_with_message_count") or []:
                meta = entry["topic_metadata"]
                qos = meta.get("offered_qos_profiles") or []
                if isinstance(qos, str):  # format <= 8: a YAML string
                    qos = yaml.safe_load(qos) or []
                topics.append(TopicInfo(
                    name=str(meta["name"]), type=str(meta["type"]),
                    serialization_format=str(meta.get("serialization_format", "cdr")),
                    offered_qos_profiles=list(qos),
                    type_description_hash=str(meta.get("type_description_hash") or ""),
                    message_count=int(entry.get("message_count", 0))))
            files = []
            for entry in content.get("files") or []:
                files.append(FileInfo(
                    path=str(entry["path"]),
                    starting_time=int(entry["starting_time"]["nanoseconds_since_epoch"]),
                    duration=int(entry["duration"]["nanoseconds"]),
                    message_count=int(entry["message_count"])))
            if not files:
                files = [FileInfo(path=str(p)) for p in content.get("relative_file_paths") or []]
            return cls(topics=topics, files=files,
                       storage_identifier=str(content.get("storage_identifier", "")),
                       version=int(content.get("version", FORMAT_VERSION)),
                       ros_distro=str(content.get("ros_distro") or ""),
                       custom_data=dict(content.get("custom_data") or {}))
        except (KeyError, TypeError, ValueError, AttributeError, yaml.YAMLError,
                RecursionError) as error:
            from pneumo_twin.errors import excerpt

            raise MetadataError(f"{source}: bad or missing key ({excerpt(str(error))})") \
                from None


def write_metadata(bag_dir, metadata):
    """Write ``<bag_dir>/metadata.yaml`` atomically (a temporary file renamed over it).

    Returns
    -------
    pathlib.Path
        The written file.
    """
    from pneumo_twin.files import atomic_write_text

    return atomic_write_text(Path(bag_dir) / METADATA_FILE, metadata.to_yaml())


def read_metadata(bag_dir):
    """The :class:`BagMetadata` of ``<bag_dir>/metadata.yaml``.

    Raises
    ------
    FileNotFoundError
        Without a ``metadata.yaml``.
    MetadataError
        For one that cannot be parsed.
    """
    from pneumo_twin.errors import TextFileError, read_text_file

    path = Path(bag_dir) / METADATA_FILE
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such file")
    try:
        text = read_text_file(path, max_bytes=64 * 1024 * 1024)
    except TextFileError as error:
        raise MetadataError(str(error)) from None
    return BagMetadata.from_yaml(text, source=str(path))
