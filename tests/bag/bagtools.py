"""Helpers of the bag tests: two independent readers, value comparison, CLI runs, processes.

Independent readers: ``mcap`` (with CRC validation) + ``mcap_ros2`` decoding, and ``rosbags``
(``rosbags.rosbag2.Reader`` + a typestore built from each connection's schema text with
``get_types_from_msg``). Neither shares code with pneumo_twin.bag.
"""
from __future__ import annotations

import dataclasses
import math
import os
import re
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROS_TESTS = HERE.parent / "ros"
if str(ROS_TESTS) not in sys.path:
    sys.path.insert(0, str(ROS_TESTS))

from rosproc import DISCOVERY_TIMEOUT, RosProcess, wait_until  # noqa: E402,F401

__all__ = ["read_mcap", "read_rosbags", "leaf_values", "same", "run_module", "RosProcess",
           "wait_until", "DISCOVERY_TIMEOUT", "mcap_files", "recorder_process", "HERE"]


def mcap_files(bag: Path) -> list[Path]:
    def index(p: Path) -> int:
        match = re.search(r"_(\d+)\.mcap$", p.name)
        return int(match.group(1)) if match else 0

    return sorted(Path(bag).glob("*.mcap"), key=index)


def read_mcap(bag: Path) -> list[tuple]:
    """``(topic, schema name, log_time, publish_time, decoded)`` of every message, with the
    ``mcap`` reader (chunk CRCs validated) and the ``mcap_ros2`` decoder."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    out = []
    for path in mcap_files(bag):
        with open(path, "rb") as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()],
                                 validate_crcs=True)
            assert reader.get_header().profile == "ros2"
            for schema, channel, message, decoded in reader.iter_decoded_messages(
                    log_time_order=False):
                assert schema.encoding == "ros2msg" and channel.message_encoding == "cdr"
                out.append((channel.topic, schema.name, message.log_time, message.publish_time,
                            decoded))
    return out


def read_rosbags(bag: Path) -> tuple[list[tuple], dict]:
    """``([(topic, type, log_time, decoded)], {topic: (type, count)})`` with ``rosbags``."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    out = []
    with Reader(bag) as reader:
        store = get_typestore(Stores.EMPTY)
        types = {}
        for connection in reader.connections:
            types.update(get_types_from_msg(connection.msgdef.data, connection.msgtype))
        store.register(types)
        counts = {c.topic: (c.msgtype, c.msgcount) for c in reader.connections}
        for connection, timestamp, raw in reader.messages():
            out.append((connection.topic, connection.msgtype, timestamp,
                        store.deserialize_cdr(raw, connection.msgtype)))
    return out, counts


def _plain(value):
    if hasattr(value, "tolist") and not isinstance(value, (bytes, str)):
        value = value.tolist()
    return value


def leaf_values(msg, path=""):
    """``{path: value}`` of every scalar leaf (rclpy, mcap_ros2 or rosbags message)."""
    fields = None
    if hasattr(type(msg), "get_fields_and_field_types"):
        fields = list(type(msg).get_fields_and_field_types())
    elif dataclasses.is_dataclass(msg) and not isinstance(msg, type):
        # rosbags keeps constants (UPPER_CASE) as fields too; ROS field names are lower case.
        fields = [f.name for f in dataclasses.fields(msg)
                  if f.name != "__msgtype__" and not f.name.isupper()]
    elif hasattr(msg, "__slots__") and not isinstance(msg, (list, tuple, str, bytes)):
        fields = [f for f in msg.__slots__ if not f.startswith("_")]
    if fields is not None:
        out = {}
        for name in fields:
            out.update(leaf_values(getattr(msg, name), f"{path}.{name}"))
        return out
    msg = _plain(msg)
    if isinstance(msg, (list, tuple)):
        out = {}
        for i, item in enumerate(msg):
            out.update(leaf_values(item, f"{path}[{i}]"))
        return out
    if isinstance(msg, bytes) and len(msg) == 1:
        msg = msg[0]
    return {path: msg}


def same(a, b) -> bool:
    """Scalar equality with NaN == NaN and numeric types unified."""
    a, b = _plain(a), _plain(b)
    if isinstance(a, bool) or isinstance(b, bool):
        return bool(a) == bool(b)
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
            return True
        return a == b
    return a == b


def run_module(module: str, *args: str, env: dict | None = None, timeout: float = 60.0):
    """``python -m module args...``: CompletedProcess (text)."""
    return subprocess.run([sys.executable, "-m", module, *map(str, args)], env=env,
                          capture_output=True, text=True, timeout=timeout,
                          stdin=subprocess.DEVNULL)


def recorder_process(output: Path, env: dict, *params: str) -> subprocess.Popen:
    """Start the recorder node (``python -m pneumo_twin.nodes.recorder``) recording to
    ``output``; extra ``name:=value`` parameters."""
    cmd = [sys.executable, "-m", "pneumo_twin.nodes.recorder", "--ros-args",
           "-r", f"__node:=pt_recorder_{os.getpid()}", "-p", f"output:={output}",
           "-p", "discovery_period_s:=0.2"]
    for item in params:
        cmd += ["-p", item]
    return subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
