"""The ``recorder`` node: record the twin's topics into a rosbag2-style MCAP bag.

Subscribes, with generic raw subscriptions (serialised bytes, no deserialisation), to every
topic whose type is in ``pneumo_msgs``, to ``/diagnostics``, to the topics named in the
``topics`` parameter and to those matching ``include_regex``, rediscovering the graph every
``discovery_period_s``. Each topic is subscribed reliable (best effort if one of its publishers
offers best effort), transient-local if all its publishers are, keep-last ``queue_depth``; the
publishers' QoS profiles go to the bag as ``offered_qos_profiles``. The subscriptions belong to
a second, never-spun node (``<name>_tap``): a timer takes everything they hold every
``drain_period_s``, so a burst costs one executor wake instead of one per message.

Messages go to :class:`pneumo_twin.bag.writer.BagWriter` at ``output``: ``log_time`` is the
receive time, ``publish_time`` the header stamp (both [ns]; see that module). A chunk reaches
the file at the latest ``flush_period_s`` after its first message arrived, so a SIGKILL loses at
most that much (``pneumo-twin bag recover`` reads the rest). On SIGINT/SIGTERM the node takes
what DDS still holds for it, closes the file (summary, footer) and writes ``metadata.yaml``.

Parameters (all read-only: fixed for the recording)
---------------------------------------------------
output : str
    Bag directory to create [path]; default ``pneumo_bag_<local date-time>``.
topics : string array
    Extra topics to record, whatever their type.
include_regex : str
    Also record every topic whose name matches (``re.search``); empty: none.
max_file_size_bytes : int
    Split into ``_1.mcap``, ... at this size [B], 0 = never.
max_file_duration_s : float
    Split at this span of receive time [s], 0 = never.
flush_period_s : float
    Longest time a message waits in memory [s], in [0.01, 1.0].
discovery_period_s : float
    Graph polling period [s], in [0.05, 10].
drain_period_s : float
    Period at which received messages are taken from DDS in one batch [s], in [0.001, 0.1];
    ``queue_depth`` must hold what arrives in that time.
queue_depth : int
    Subscription history depth [messages], in [1, 100000]; default 10000 (DDS keeps at most
    that many unread messages per topic, e.g. 2 MB of ActuatorState).
compression : str
    ``zstd`` (falls back to lz4), ``lz4`` or ``none``.
fsync : bool
    fsync after every flushed chunk.

Offers: Recorder, PARAMS, main.
"""

from __future__ import annotations

import re
import sys
import time

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from pneumo_twin.bag.metadata import qos_dict_from_profile
from pneumo_twin.bag.msgdef import MessageDefinitionError, header_stamp_ns, import_message_type
from pneumo_twin.bag.writer import BagWriter
from pneumo_twin.nodes.params import NodeStartError, Param, declare_params
from pneumo_twin.nodes.runtime import TwinNode, node_main
from pneumo_twin.nodes.interface import DIAGNOSTICS_TOPIC

__all__ = ["Recorder", "PARAMS", "main"]

RECORDED_PACKAGE = "pneumo_msgs"
DEFAULT_QUEUE_DEPTH = 10000
"""Keep-last depth of each subscription [messages]: at 30,000 msg/s it holds 0.33 s, enough
for the drain timer to be late on a busy two-core machine (measured stalls up to 0.18 s)."""


PARAMS = (
    Param("output", "", "bag directory to create [path]; empty: pneumo_bag_<local date-time>"),
    Param("topics", [""], "extra topics to record, any type (string array)"),
    Param("include_regex", "", "record topics whose name matches this Python regex "
                               "(re.search); empty: none"),
    Param("max_file_size_bytes", 0, "split the bag into a new file at this size [B], "
                                    "0 = never", integers=(0, 2**62)),
    Param("max_file_duration_s", 0.0, "split the bag at this span of receive time [s], "
                                      "0 = never", floats=(0.0, 1e9)),
    Param("flush_period_s", 1.0, "longest time a received message stays in memory before "
                                 "it is written [s]", floats=(0.01, 1.0)),
    Param("discovery_period_s", 0.5, "period of the graph look-up for new topics [s]",
          floats=(0.05, 10.0)),
    Param("drain_period_s", 0.01, "period at which received messages are taken from DDS "
                                  "and written [s]", floats=(0.001, 0.1)),
    Param("queue_depth", DEFAULT_QUEUE_DEPTH, "keep-last depth of each subscription "
                                              "[messages]", integers=(1, 100000)),
    Param("compression", "zstd", "chunk compression: zstd (falls back to lz4), lz4 or none"),
    Param("fsync", False, "fsync the file after every flushed chunk"),
)


class Recorder(TwinNode):
    """Record pneumo_msgs topics (and others by name or regex) into an MCAP bag directory.

    Raises
    ------
    NodeStartError
        For a parameter outside its range, a bad regex or compression name, or an ``output``
        that exists and is not an empty directory (one line naming it).
    """

    def __init__(self, node_name="recorder", **kwargs):
        super().__init__(node_name, **kwargs)
        values = declare_params(self, PARAMS)
        value = values.__getitem__
        self._extra_topics = {self.resolve_topic_name(t) for t in (value("topics") or []) if t}
        pattern = value("include_regex")
        try:
            self._regex = re.compile(pattern) if pattern else None
        except re.error as error:
            raise NodeStartError(f"include_regex = {pattern!r}: not a regular expression "
                                 f"({error})") from None
        self._depth = int(value("queue_depth"))
        flush_period = float(value("flush_period_s"))
        output = value("output") or time.strftime("pneumo_bag_%Y_%m_%d-%H_%M_%S")
        try:
            self._writer = BagWriter(output, compression=value("compression"),
                                     flush_period=flush_period,
                                     max_file_size_bytes=int(value("max_file_size_bytes")),
                                     max_file_duration_s=float(value("max_file_duration_s")),
                                     fsync=bool(value("fsync")))
        except (ValueError, OSError) as error:
            raise NodeStartError(str(error)) from None
        self._recorded = {}  # topic -> (subscription, callback)
        # The subscriptions live on a tap node that no executor spins: the drain timer takes
        # their messages in batches, so a burst costs one executor wake, not one per message.
        self._tap = Node(f"{self.get_name()}_tap", context=self.context,
                         namespace=self.get_namespace(), use_global_arguments=False,
                         start_parameter_services=False, enable_rosout=False)
        self._refused = set()
        self._closed = False
        self._flush_timer = self.create_timer(flush_period / 10.0, self._on_flush_timer)
        self._drain_timer = self.create_timer(float(value("drain_period_s")), self.drain)
        self._discovery_timer = self.create_timer(float(value("discovery_period_s")),
                                                  self.discover)
        self.get_logger().info(f"recording to {self._writer.path}")
        self.discover()

    # -- discovery -------------------------------------------------------------------------

    def wanted(self, name, types):
        """Whether topic ``name`` with its advertised ``types`` is to be recorded."""
        if any(t.startswith(f"{RECORDED_PACKAGE}/") for t in types):
            return True
        if name == DIAGNOSTICS_TOPIC or name in self._extra_topics:
            return True
        return self._regex is not None and self._regex.search(name) is not None

    def discover(self):
        """Subscribe to every wanted topic of the graph not yet subscribed (timer callback)."""
        for name, types in self.get_topic_names_and_types():
            if name in self._recorded or name in self._refused:
                continue
            if not self.wanted(name, types):
                continue
            if len(types) != 1:
                self._refuse(name, f"advertised with {len(types)} types {types}")
                continue
            publishers = self.get_publishers_info_by_topic(name)
            if not publishers:
                continue  # only subscribers so far: nothing to record, QoS unknown
            try:
                self._subscribe(name, types[0], publishers)
            except MessageDefinitionError as error:
                self._refuse(name, str(error))

    def _refuse(self, name, reason):
        self._refused.add(name)
        self.get_logger().warning(f"not recording {name}: {reason}")

    def _subscribe(self, name, type_name, publishers):
        msg_type = import_message_type(type_name)
        offered = [info.qos_profile for info in publishers]
        reliable = all(q.reliability == ReliabilityPolicy.RELIABLE for q in offered)
        latched = all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offered)
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=self._depth,
            reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
        type_hash = _rihs(getattr(publishers[0], "topic_type_hash", None))
        topic_id = self._writer.add_topic(
            name, type_name, offered_qos_profiles=[qos_dict_from_profile(q) for q in offered],
            type_hash=type_hash or None)
        callback = self._callback(topic_id)
        subscription = self._tap.create_subscription(msg_type, name, callback, qos, raw=True)
        self._recorded[name] = (subscription, callback)
        self.get_logger().info(f"recording {name} [{type_name}]")

    def _callback(self, topic_id):
        write = self._writer.write
        now = time.time_ns
        if self._writer.has_header(topic_id):
            stamp = header_stamp_ns

            def on_message(data):
                write(topic_id, data, now(), stamp(data))
        else:
            def on_message(data):
                write(topic_id, data, now())
        return on_message

    # -- writing -------------------------------------------------------------------------------

    @property
    def message_counts(self):
        """Messages written per topic."""
        return self._writer.message_counts

    @property
    def bag_path(self):
        """The bag directory."""
        return self._writer.path

    def _on_flush_timer(self):
        self._writer.flush_if_due()

    def drain(self):
        """Write every message DDS already holds for the subscriptions (timer callback, and
        once more on close).

        Returns
        -------
        int
            Messages taken.
        """
        taken = 0
        for subscription, callback in self._recorded.values():
            handle = subscription.handle
            with handle:
                while True:
                    result = handle.take_message(subscription.msg_type, True)
                    if result is None:
                        break
                    callback(result[0])
                    taken += 1
        return taken

    def close(self):
        """Take what DDS still holds, close the file and write ``metadata.yaml`` (idempotent).

        Returns
        -------
        BagMetadata
        """
        if not self._closed:
            self._closed = True
            self.drain()
            metadata = self._writer.close()
            line = (f"closed {self._writer.path}: {metadata.message_count} message(s) on "
                    f"{len(metadata.topics)} topic(s)")
            if self.context.ok():
                self.get_logger().info(line)
            else:  # after SIGINT/SIGTERM /rosout is gone
                print(f"[recorder] {line}", file=sys.stderr, flush=True)
        return self._writer.close()

    def destroy_node(self):
        self.close()
        self._tap.destroy_node()
        return super().destroy_node()


def _rihs(type_hash):
    """``RIHS01_<hex>`` of an rclpy TypeHash (or its dict form), ``""`` when unset."""
    if isinstance(type_hash, dict):
        version, value = type_hash.get("version", -1), type_hash.get("value", b"")
    else:
        version, value = getattr(type_hash, "version", -1), getattr(type_hash, "value", b"")
    if not isinstance(version, int) or version < 1 or not value or not any(value):
        return ""
    return f"RIHS{version:02d}_{bytes(value).hex()}"


def main(argv=None):
    """Entry point of ``recorder``: run until SIGINT/SIGTERM, then close the bag."""
    return node_main("recorder", "Record the pneumo-twin topics into a rosbag2 MCAP bag "
                     "(see docs/interface.md).", PARAMS, Recorder, argv)


if __name__ == "__main__":
    sys.exit(main())
