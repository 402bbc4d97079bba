"""Generic, deterministic filling and comparison of ROS 2 messages.

``fill(cls)`` builds a message whose every field (recursively: nested
messages, arrays, sequences, strings) holds a non-default value, some floats
NaN. The values depend only on the message type, so a publisher process and
a subscriber process build the same expected message independently.
``diff(a, b)`` lists the fields that differ (NaN equals NaN).

Imported by the tests and by publish_all.py (a subprocess); needs only the
generated message modules and rosidl_parser.
"""
from __future__ import annotations

import array
import importlib
import math
from collections.abc import Iterator
from typing import Any

try:
    from rosidl_parser import definition as d
except ModuleNotFoundError:  # no ROS: the `ros` marker skips (or, in CI, fails) the tests
    d = None

_SIGNED = {"int8", "int16", "int32", "int64"}
_UNSIGNED = {"uint8", "uint16", "uint32", "uint64"}
_FLOATS = {"float", "double", "long double"}
SEQUENCE_LENGTH = 3


def message_class(type_name: str) -> type:
    """``"pkg/msg/Name"`` (or ``"pkg/Name"``) -> the Python message class."""
    parts = type_name.split("/")
    pkg, name = parts[0], parts[-1]
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


def interface_types(package: str) -> list[str]:
    """Every message type of an installed interface package, from the ament index."""
    from ament_index_python import get_resource

    content, _ = get_resource("rosidl_interfaces", package)
    return sorted(
        f"{package}/{line[:-4]}"
        for line in content.splitlines()
        if line.startswith("msg/") and line.endswith(".msg")
    )


class _Counter:
    def __init__(self) -> None:
        self.i = 0

    def next(self) -> int:
        self.i += 1
        return self.i


def _scalar(t: d.AbstractType, c: _Counter) -> Any:
    if isinstance(t, d.NamespacedType):
        return _fill_message(message_class("/".join([*t.namespaces, t.name])), c)
    k = c.next()
    if isinstance(t, (d.AbstractString, d.AbstractWString)):
        s = f"v{k}-äß✓"
        if isinstance(t, (d.BoundedString, d.BoundedWString)):
            s = s[: t.maximum_size]
        return s
    if not isinstance(t, d.BasicType):
        raise TypeError(f"unsupported field type {t!r}")
    name = t.typename
    if name == "boolean":
        return True
    if name == "octet":
        return bytes([1 + k % 250])
    if name in ("char", "wchar"):
        return chr(ord("a") + k % 26)
    if name in _SIGNED:
        return (1 + k % 100) * (-1 if k % 2 else 1)
    if name in _UNSIGNED:
        return 1 + k % 200
    if name in _FLOATS:
        # Every 4th float is NaN; the others are exact in float32 too.
        return math.nan if k % 4 == 1 else (k % 1000) * (-1.5 if k % 2 else 1.5) + 0.25
    raise TypeError(f"unsupported basic type {name!r}")


def _value(t: d.AbstractType, c: _Counter) -> Any:
    if isinstance(t, d.Array):
        return [_scalar(t.value_type, c) for _ in range(t.size)]
    if isinstance(t, d.AbstractSequence):
        n = SEQUENCE_LENGTH
        if isinstance(t, d.BoundedSequence):
            n = min(n, t.maximum_size)
        return [_scalar(t.value_type, c) for _ in range(n)]
    return _scalar(t, c)


def _fill_message(cls: type, c: _Counter) -> Any:
    msg = cls()
    for field, slot_type in zip(cls.get_fields_and_field_types(), cls.SLOT_TYPES):
        setattr(msg, field, _value(slot_type, c))
    return msg


def fill(cls: type) -> Any:
    """A ``cls`` message with every field set to a deterministic non-default value."""
    return _fill_message(cls, _Counter())


def _is_message(v: Any) -> bool:
    return hasattr(type(v), "get_fields_and_field_types")


def _plain(v: Any) -> Any:
    if isinstance(v, array.array):
        return v.tolist()
    if hasattr(v, "tolist") and not isinstance(v, (bytes, str)):  # numpy array
        return v.tolist()
    return v


def _same_scalar(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return type(a) is type(b) and a == b


def leaves(msg: Any, path: str = "") -> Iterator[tuple[str, Any]]:
    """Yield ``(path, value)`` for every scalar leaf of a message (or list)."""
    if _is_message(msg):
        for field in type(msg).get_fields_and_field_types():
            yield from leaves(getattr(msg, field), f"{path}.{field}")
        return
    msg = _plain(msg)
    if isinstance(msg, (list, tuple)):
        for i, x in enumerate(msg):
            yield from leaves(x, f"{path}[{i}]")
        return
    yield path, msg


def is_default_scalar(v: Any) -> bool:
    """True for the values a freshly constructed message holds: 0, "", False, 0 bytes."""
    if isinstance(v, float) and math.isnan(v):
        return False
    return v in (0, "", b"\x00")  # False == 0 too


def diff(a: Any, b: Any, path: str = "") -> Iterator[str]:
    """Yield ``"path: a != b"`` for every leaf where ``a`` and ``b`` differ."""
    if _is_message(a) or _is_message(b):
        if type(a) is not type(b):
            yield f"{path or '.'}: type {type(a).__name__} != {type(b).__name__}"
            return
        for field in type(a).get_fields_and_field_types():
            yield from diff(getattr(a, field), getattr(b, field), f"{path}.{field}")
        return
    a, b = _plain(a), _plain(b)
    if isinstance(a, (list, tuple)) or isinstance(b, (list, tuple)):
        if not isinstance(a, (list, tuple)) or not isinstance(b, (list, tuple)) or len(a) != len(b):
            yield f"{path}: {a!r} != {b!r}"
            return
        for i, (x, y) in enumerate(zip(a, b)):
            yield from diff(x, y, f"{path}[{i}]")
        return
    if not _same_scalar(a, b):
        yield f"{path}: {a!r} != {b!r}"
