"""Full ROS 2 message definitions for bag schemas, from the installed interface packages.

A rosbag2 MCAP file stores, for each topic type, a ``ros2msg`` schema: the ``.msg`` text of the
type followed by the text of every type it uses, each one introduced by a separator line of 80
``=`` and a ``MSG: pkg/Type`` line, exactly as ``rosbag2_storage_mcap`` writes it (dependencies
depth first, each type once, the dependencies of one type in sorted order). Readers (``ros2 bag``,
Foxglove, ``mcap_ros2``, ``rosbags``) rebuild the types from that text alone.

The ``.msg`` files are found through the ament index (``share/<pkg>/msg/<Type>.msg``), the
type hashes (``RIHS01_...``) in the ``.json`` type descriptions that rosidl installs beside them.
No rclpy is needed.

Offers
------
MessageDefinitionError
    A type whose definition cannot be found or parsed (a ``ValueError``).
normalize_type
    ``"pkg/Type"`` or ``"pkg/msg/Type"`` -> ``"pkg/msg/Type"``.
full_definition
    The concatenated definition text of a type and its dependencies.
type_description_hash
    The ``RIHS01_...`` hash of an installed type, or ``""``.
has_leading_header
    Whether a definition's first field is ``std_msgs/Header header``.
header_stamp_ns
    The ``header.stamp`` of a CDR payload whose first field is a header [ns].
import_message_type
    The Python class of an installed message type.
"""

from __future__ import annotations

import functools
import importlib
import json
import re
import struct
from pathlib import Path

__all__ = ["MessageDefinitionError", "SEPARATOR", "normalize_type", "full_definition",
           "type_description_hash", "has_leading_header", "header_stamp_ns",
           "import_message_type"]

SEPARATOR = "=" * 80
"""The line that separates the types of a concatenated ``ros2msg`` definition."""

_PRIMITIVES = frozenset({
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
    "uint32", "int64", "uint64", "string", "wstring", "time", "duration"})
# rosbag2's MSG_FIELD_TYPE_REGEX: a field's type at the start of a line, optional bounds.
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:<=\d+)?(?:\[(?:<=)?\d*\])?\s+\w+")
_FIRST_FIELD = re.compile(r"^\s*([a-zA-Z0-9_/]+)(?:<=\d+)?(?:\[(?:<=)?\d*\])?\s+(\w+)\s*(=)?")
_STAMP = struct.Struct("<iI")
_STAMP_BE = struct.Struct(">iI")


class MessageDefinitionError(ValueError):
    """A message type whose ``.msg`` definition cannot be found or read.

    Parameters
    ----------
    type_name : str
        The type, ``pkg/msg/Type``.
    reason : str
        What went wrong.
    """

    def __init__(self, type_name, reason):
        self.type_name = type_name
        self.reason = reason
        super().__init__(f"message type {type_name}: {reason}")


def normalize_type(type_name):
    """``"pkg/Type"`` or ``"pkg/msg/Type"`` -> ``"pkg/msg/Type"``.

    Raises
    ------
    MessageDefinitionError
        For a name that is neither form.
    """
    parts = str(type_name).strip("/").split("/")
    if len(parts) == 2 and all(parts):
        return f"{parts[0]}/msg/{parts[1]}"
    if len(parts) == 3 and parts[1] == "msg" and parts[0] and parts[2]:
        return "/".join(parts)
    raise MessageDefinitionError(type_name, "not a message type name (expected pkg/msg/Type)")


def _share_file(type_name, suffix):
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    package, _, name = normalize_type(type_name).split("/")
    try:
        share = Path(get_package_share_directory(package))
    except (PackageNotFoundError, LookupError, ValueError):
        raise MessageDefinitionError(
            type_name, f"package {package} is not on AMENT_PREFIX_PATH") from None
    return share / "msg" / f"{name}{suffix}"


@functools.cache
def _msg_text(type_name):
    path = _share_file(type_name, ".msg")
    try:
        return path.read_text(encoding="utf-8")
    except OSError as error:
        raise MessageDefinitionError(type_name, f"cannot read {path}: {error.strerror}") from None


def _dependencies(text, package):
    """Non-primitive field types of a ``.msg`` text, as ``pkg/Type``, sorted (rosbag2 order)."""
    found = set()
    for match in _FIELD_TYPE.finditer(text):
        field_type = match.group(1)
        if field_type in _PRIMITIVES:
            continue
        if "/" not in field_type:
            field_type = f"{package}/{field_type}"
        elif field_type.count("/") == 2:
            pkg, _, name = field_type.split("/")
            field_type = f"{pkg}/{name}"
        found.add(field_type)
    return sorted(found)


@functools.cache
def full_definition(type_name):
    """The ``ros2msg`` schema text of an installed message type.

    Parameters
    ----------
    type_name : str
        ``pkg/msg/Type`` (or ``pkg/Type``).

    Returns
    -------
    str
        The type's ``.msg`` text, then for each type it depends on (recursively, depth first,
        each once) ``"\\n" + "=" * 80 + "\\nMSG: pkg/Type\\n"`` and that type's text.

    Raises
    ------
    MessageDefinitionError
        When a ``.msg`` file of the type or of a dependency is not installed.
    """
    root = normalize_type(type_name)
    seen = set()

    def append(name, depth):
        if depth > 50:
            raise MessageDefinitionError(root, "dependency chain deeper than 50 types")
        text = _msg_text(name)
        result = text
        for dep in _dependencies(text, name.split("/")[0]):
            if dep in seen:
                continue
            seen.add(dep)
            result += f"\n{SEPARATOR}\nMSG: {dep}\n" + append(normalize_type(dep), depth + 1)
        return result

    return append(root, 0)


@functools.cache
def type_description_hash(type_name):
    """The ROS 2 type hash (``RIHS01_<sha256>``) of an installed type, or ``""`` if unknown."""
    try:
        path = _share_file(type_name, ".json")
        content = json.loads(path.read_text(encoding="utf-8"))
    except (MessageDefinitionError, OSError, ValueError):
        return ""
    wanted = normalize_type(type_name)
    for entry in content.get("type_hashes", []):
        if entry.get("type_name") == wanted:
            return str(entry.get("hash_string", ""))
    return ""


def has_leading_header(definition):
    """True when the first field of a ``.msg`` (or full) definition is ``std_msgs/Header header``.

    Such a payload starts, after its 4-byte CDR encapsulation header, with ``header.stamp``
    (int32 sec, uint32 nanosec): :func:`header_stamp_ns` reads it without deserialising.
    """
    for raw_line in str(definition).split("\n"):
        line = raw_line.split("#", 1)[0]
        if not line.strip():
            continue
        if line.startswith(SEPARATOR[:3]):
            return False
        match = _FIRST_FIELD.match(line)
        if match is None:
            return False
        if match.group(3):  # a constant, not a field
            continue
        return match.group(1) in ("std_msgs/Header", "std_msgs/msg/Header", "Header") \
            and match.group(2) == "header"
    return False


def header_stamp_ns(data):
    """``header.stamp`` of a CDR-serialised message that starts with a std_msgs/Header [ns].

    Parameters
    ----------
    data : bytes
        The serialised message (CDR, with its 4-byte encapsulation header).

    Returns
    -------
    int or None
        ``sec * 1e9 + nanosec`` in the clock the publisher stamped with (for the twin's nodes,
        model time), or None for a payload too short to hold a stamp.
    """
    if len(data) < 12:
        return None
    sec, nanosec = (_STAMP if data[1] & 1 else _STAMP_BE).unpack_from(data, 4)
    return sec * 1_000_000_000 + nanosec


def import_message_type(type_name):
    """The Python class of an installed message type ``pkg/msg/Type``.

    Raises
    ------
    MessageDefinitionError
        When the package's Python module or the class is not importable.
    """
    package, _, name = normalize_type(type_name).split("/")
    try:
        module = importlib.import_module(f"{package}.msg")
        return getattr(module, name)
    except (ImportError, AttributeError):
        raise MessageDefinitionError(
            type_name, f"no Python type {package}.msg.{name} installed") from None
