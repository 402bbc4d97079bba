"""The ``hmi_bridge`` node: every twin topic and ``/diagnostics`` on the Foxglove WebSocket
protocol.

A thin adapter around :class:`pneumo_twin.hmi.server.HmiServer` (the protocol server and the
dashboard's HTTP server, on a thread of their own):

- every ``discovery_period`` it reads the graph; each topic of a ``pneumo_msgs`` type (and
  ``/diagnostics``, and those matching ``include_regex``) that has a publisher is advertised,
  with the foxglove_bridge channel shape (``cdr``, ``ros2msg`` schema, see ``hmi/channels.py``);
  a topic whose publishers are all gone is unadvertised;
- a topic gets a raw (serialised, never deserialised) DDS subscription only while some client
  subscribes to it, except topics whose publishers are transient local (cycle reports, energy):
  those are subscribed as soon as advertised, and a new client gets their last
  ``history_depth`` messages first, as a late-joining DDS subscriber would;
- the subscriptions belong to a second, never-spun node (``<name>_tap``), as the recorder's: a
  timer takes everything they hold every ``drain_period`` and hands the bytes to the subscribed
  clients' bounded queues (``queue_depth``), so a burst costs one executor wake, not one per
  message; a client that reads too slowly loses its oldest messages, counted, and never delays
  the twin;
- ``/diagnostics`` at ~1 Hz: clients, advertised and forwarded topics, messages forwarded and
  dropped (per client and in all); WARN while messages are being dropped.

Offers: HmiBridge, PARAMS, main.
"""

from __future__ import annotations

import re
import threading
import time

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from pneumo_twin.bag.msgdef import MessageDefinitionError, import_message_type
from pneumo_twin.hmi.channels import channel_spec
from pneumo_twin.hmi.server import HmiServer
from pneumo_twin.nodes import interface
from pneumo_twin.nodes.diagnostics import Diagnostics
from pneumo_twin.nodes.params import (DIAGNOSTICS_PERIOD_PARAM, NodeStartError, Param,
                                      declare_params, range_check_callback)
from pneumo_twin.nodes.runtime import TwinNode, node_main

__all__ = ["HmiBridge", "PARAMS", "main"]

SERVED_PACKAGE = "pneumo_msgs"
SUBSCRIPTION_DEPTH = 100   # [messages] keep-last depth of each DDS subscription
SYNC_PERIOD = 0.05         # [s] longest wait from a client's (un)subscription to the DDS one

PARAMS = (
    Param("port", 8765, "Foxglove WebSocket port [TCP port]; 0: any free port",
          integers=(0, 65535)),
    Param("http_port", 8080, "dashboard HTTP port [TCP port]; 0: any free port, -1: no "
                             "dashboard", integers=(-1, 65535)),
    Param("address", "0.0.0.0", "address to listen on: 0.0.0.0 every interface, 127.0.0.1 "
                                "this host only"),
    Param("queue_depth", 1024, "outgoing queue of each client [messages]; when full, its "
                               "oldest message is dropped (counted)", integers=(1, 1_000_000)),
    Param("send_buffer", 131072, "kernel send buffer of each client socket [B] (SO_SNDBUF); "
                                 "0: the system's autotuned one", integers=(0, 1 << 26)),
    Param("history_depth", 100, "messages kept per transient-local topic for new clients "
                                "[messages]", integers=(1, 100_000)),
    Param("drain_period", 0.01, "period at which received messages are taken from DDS and "
                                "queued for the clients [s]", floats=(0.001, 0.1)),
    Param("discovery_period", 1.0, "period of the graph look-up for new and gone topics [s]",
          floats=(0.05, 60.0)),
    Param("include_regex", "", "also serve topics whose name matches this Python regex "
                               "(re.search); empty: pneumo_msgs topics and /diagnostics only"),
    DIAGNOSTICS_PERIOD_PARAM,
)


class HmiBridge(TwinNode):
    """Foxglove WebSocket bridge of the twin (see the module docstring)."""

    def __init__(self, node_name="hmi_bridge", **kwargs):
        super().__init__(node_name, **kwargs)
        values = declare_params(self, PARAMS)
        pattern = values["include_regex"]
        try:
            self.regex = re.compile(pattern) if pattern else None
        except re.error as error:
            raise NodeStartError(f"parameter include_regex = {pattern!r}: not a regular "
                                 f"expression ({error})") from None
        http_port = values["http_port"]
        self.server = HmiServer(values["address"], values["port"],
                                None if http_port < 0 else http_port,
                                queue_capacity=values["queue_depth"],
                                history_depth=values["history_depth"],
                                send_buffer=values["send_buffer"])
        try:
            self.port, self.http_port = self.server.start()
        except OSError as error:
            raise NodeStartError(f"cannot serve on {values['address']} (port {values['port']}, "
                                 f"http_port {http_port}): {error}") from None
        # The subscriptions live on a tap node that no executor spins (see the docstring).
        self._tap = Node(f"{self.get_name()}_tap", context=self.context,
                         namespace=self.get_namespace(), use_global_arguments=False,
                         start_parameter_services=False, enable_rosout=False)
        self.subscriptions_by_topic = {}   # topic -> rclpy subscription (raw, on the tap)
        self.forwarded = {}                # topic -> messages received and handed on
        self.refused = {}                  # topic -> reason
        self._qos = {}                     # topic -> QoSProfile of its subscription
        self._dropped_reported = 0
        # The server calls back from its own thread; the executor (the EventsExecutor takes
        # no guard conditions) applies the change at the next tick of a short timer.
        self._subscriptions_changed = threading.Event()
        self.server.on_subscriptions_changed = self._subscriptions_changed.set
        self.sync_timer = self.create_timer(SYNC_PERIOD, self._sync_if_changed)
        self.diagnostics = Diagnostics(self, "pneumo_twin/plant/hmi_bridge", "hmi_bridge",
                                       values["diagnostics_period"], self.collect_diagnostics)
        self.add_on_set_parameters_callback(range_check_callback(PARAMS))
        self.add_post_set_parameters_callback(self.on_parameters_set)
        self.discovery_timer = self.create_timer(values["discovery_period"], self.discover)
        self.drain_timer = self.create_timer(values["drain_period"], self.drain)
        dashboard = f", dashboard on http://{values['address']}:{self.http_port}/" \
            if self.http_port is not None else ""
        self.get_logger().info(f"serving on ws://{values['address']}:{self.port}{dashboard}")
        self.discover()

    def on_parameters_set(self, parameters):
        for parameter in parameters:
            if parameter.name == "diagnostics_period":
                self.diagnostics.set_period(float(parameter.value))

    # -- graph -------------------------------------------------------------------------------

    def wanted(self, name, types):
        """Whether topic ``name`` with its advertised ``types`` is served."""
        if any(t.startswith(f"{SERVED_PACKAGE}/") for t in types):
            return True
        if name == interface.DIAGNOSTICS_TOPIC:
            return True
        return self.regex is not None and self.regex.search(name) is not None

    def discover(self):
        """Advertise new topics, unadvertise gone ones (timer callback)."""
        served = self.server.advertised()
        present = set()
        for name, types in self.get_topic_names_and_types():
            if name in self.refused or not self.wanted(name, types):
                continue
            publishers = self.get_publishers_info_by_topic(name)
            if not publishers:
                continue
            present.add(name)
            if name in served:
                continue
            if len(types) != 1:
                self._refuse(name, f"advertised with {len(types)} types {types}")
                continue
            offered = [info.qos_profile for info in publishers]
            latched = all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offered)
            reliable = all(q.reliability == ReliabilityPolicy.RELIABLE for q in offered)
            try:
                spec = channel_spec(name, types[0], latched=latched)
                import_message_type(spec.type_name)
            except MessageDefinitionError as error:
                self._refuse(name, str(error))
                continue
            self._qos[name] = QoSProfile(
                history=HistoryPolicy.KEEP_LAST, depth=SUBSCRIPTION_DEPTH,
                reliability=ReliabilityPolicy.RELIABLE if reliable
                else ReliabilityPolicy.BEST_EFFORT,
                durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                else DurabilityPolicy.VOLATILE)
            self.server.advertise(spec)
            self.get_logger().info(f"advertising {name} [{spec.type_name}]")
        for name in set(served) - present:
            self.server.unadvertise(name)
            self.get_logger().info(f"unadvertised {name}: no publisher left")
        self.sync_subscriptions()

    def _refuse(self, name, reason):
        self.refused[name] = reason
        self.get_logger().warning(f"not serving {name}: {reason}")

    def _sync_if_changed(self):
        if self._subscriptions_changed.is_set():
            self._subscriptions_changed.clear()
            self.sync_subscriptions()

    def sync_subscriptions(self):
        """Hold a DDS subscription for exactly the topics the server needs (timer callbacks)."""
        wanted = self.server.subscribed_topics() & set(self.server.advertised())
        for name in set(self.subscriptions_by_topic) - wanted:
            self.drain_topic(name)
            self._tap.destroy_subscription(self.subscriptions_by_topic.pop(name))
        for name in sorted(wanted - set(self.subscriptions_by_topic)):
            spec = self.server.advertised()[name]
            msg_type = import_message_type(spec.type_name)
            self.forwarded.setdefault(name, 0)
            self.subscriptions_by_topic[name] = self._tap.create_subscription(
                msg_type, name, _never_called, self._qos[name], raw=True)

    def drain(self):
        """Queue every message DDS holds for the subscriptions (timer callback).

        Returns
        -------
        int
            Messages taken.
        """
        return sum(self.drain_topic(name) for name in list(self.subscriptions_by_topic))

    def drain_topic(self, name):
        subscription = self.subscriptions_by_topic[name]
        publish = self.server.publish
        taken = 0
        handle = subscription.handle
        with handle:
            while True:
                result = handle.take_message(subscription.msg_type, True)
                if result is None:
                    break
                publish(name, result[0], time.time_ns())
                taken += 1
        self.forwarded[name] += taken
        return taken

    # -- diagnostics ---------------------------------------------------------------------------

    def collect_diagnostics(self):
        clients = self.server.client_stats()
        dropped = self.server.dropped
        dropping = dropped > self._dropped_reported
        self._dropped_reported = dropped
        slow = [c for c in clients if c.dropped]
        level = "WARN" if dropping else "OK"
        message = (f"{len(clients)} client(s), {len(self.server.advertised())} topic(s) "
                   f"advertised, {len(self.subscriptions_by_topic)} subscribed")
        if dropping:
            message += "; dropping messages for slow client(s) " + ", ".join(
                f"{c.id} ({c.address})" for c in slow)
        values = {"port": self.port, "http_port": self.http_port if self.http_port else -1,
                  "clients": len(clients), "advertised": len(self.server.advertised()),
                  "subscribed_topics": ",".join(sorted(self.subscriptions_by_topic)),
                  "forwarded": sum(self.forwarded.values()), "dropped": dropped,
                  "refused": ",".join(sorted(self.refused))}
        for client in clients:
            prefix = f"client.{client.id}"
            values[f"{prefix}.address"] = client.address
            values[f"{prefix}.subscriptions"] = client.subscriptions
            values[f"{prefix}.queued"] = client.queued
            values[f"{prefix}.sent"] = client.sent
            values[f"{prefix}.dropped"] = client.dropped
        return level, message, values

    def destroy_node(self):
        self.server.stop()
        self._tap.destroy_node()
        return super().destroy_node()

    def finish(self, timeout=1.0):
        """Publish the last diagnostics (wait up to ``timeout`` [s] for their delivery)."""
        self.diagnostics.flush(timeout)


def _never_called(_):
    """Callback of the tap's subscriptions (the tap is never spun: :meth:`HmiBridge.drain`)."""


def main(argv=None):
    """Entry point of ``hmi_bridge``."""
    return node_main("hmi_bridge", "Serve every twin topic and /diagnostics on the Foxglove "
                     "WebSocket protocol, and the plant dashboard over HTTP (see "
                     "docs/interface.md).", PARAMS, HmiBridge, argv)


if __name__ == "__main__":
    raise SystemExit(main())
