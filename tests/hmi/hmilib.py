"""Helpers of the HMI bridge tests: Foxglove WebSocket clients that share no code with the bridge.

- ``FoxgloveClient``: a reading client (``websockets``' synchronous client): channels as
  advertised, subscriptions, binary message data with the receive time.
- ``StalledClient``: a raw-socket client with a 4 KiB receive buffer that reads the server's
  greeting and advertisement, subscribes, and then never reads again.
- ``rosbags_decoder``: decode a channel's CDR payloads with ``rosbags`` from the advertised
  ``ros2msg`` schema text alone.
- ``open_fds``, ``thread_names``: what a leak check counts.
"""
from __future__ import annotations

import base64
import json
import os
import socket
import struct
import threading
import time

SUBPROTOCOL = "foxglove.websocket.v1"
MESSAGE_DATA = 1


class FoxgloveClient:
    """A reading Foxglove WebSocket client (the protocol as documented, nothing of the bridge)."""

    def __init__(self, port, host="127.0.0.1"):
        from websockets.sync.client import connect

        self.ws = connect(f"ws://{host}:{port}", subprotocols=[SUBPROTOCOL], max_size=None,
                          open_timeout=10).__enter__()
        self.server_info = None
        self.channels = {}            # id -> channel (as advertised)
        self.subscriptions = {}       # subscription id -> channel id
        self.unadvertised = []
        self._next = 1

    def close(self):
        self.ws.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def by_topic(self):
        return {c["topic"]: c for c in self.channels.values()}

    def _handle_text(self, text):
        msg = json.loads(text)
        if msg["op"] == "serverInfo":
            self.server_info = msg
        elif msg["op"] == "advertise":
            for channel in msg["channels"]:
                self.channels[channel["id"]] = channel
        elif msg["op"] == "unadvertise":
            for channel_id in msg["channelIds"]:
                self.channels.pop(channel_id, None)
                self.unadvertised.append(channel_id)
        return msg

    def wait_for_topics(self, topics, timeout=15.0):
        """Read until every topic in ``topics`` is advertised; return ``{topic: channel}``."""
        deadline = time.monotonic() + timeout
        while not set(topics) <= set(self.by_topic()):
            if time.monotonic() > deadline:
                raise TimeoutError(f"not advertised within {timeout:g} s: "
                                   f"{sorted(set(topics) - set(self.by_topic()))}")
            self.receive(min(0.5, max(0.01, deadline - time.monotonic())))
        return {t: self.by_topic()[t] for t in topics}

    def subscribe(self, topics):
        """Subscribe to ``topics`` (advertised); return ``{subscription id: topic}``."""
        channels = self.by_topic()
        subs = []
        for topic in topics:
            sub_id = self._next
            self._next += 1
            self.subscriptions[sub_id] = channels[topic]["id"]
            subs.append({"id": sub_id, "channelId": channels[topic]["id"]})
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
        return {s["id"]: self.channels[s["channelId"]]["topic"] for s in subs}

    def unsubscribe(self, sub_ids):
        self.ws.send(json.dumps({"op": "unsubscribe", "subscriptionIds": list(sub_ids)}))
        for sub_id in sub_ids:
            self.subscriptions.pop(sub_id, None)

    def receive(self, timeout):
        """One message: ``("text", dict)``, ``("data", (topic, log_time_ns, payload,
        receive_time_ns))`` or None after ``timeout`` [s]."""
        try:
            frame = self.ws.recv(timeout=timeout)
        except TimeoutError:
            return None
        if isinstance(frame, str):
            return "text", self._handle_text(frame)
        received = time.time_ns()
        opcode, sub_id, log_time = struct.unpack_from("<BIQ", frame, 0)
        assert opcode == MESSAGE_DATA, f"unexpected binary opcode {opcode}"
        channel = self.channels.get(self.subscriptions.get(sub_id))
        topic = channel["topic"] if channel else None
        return "data", (topic, log_time, bytes(frame[13:]), received)

    def collect(self, predicate, timeout, what):
        """Data messages until ``predicate(messages)``; TimeoutError naming ``what``."""
        messages = []
        deadline = time.monotonic() + timeout
        while not predicate(messages):
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError(f"{what}: not within {timeout:g} s "
                                   f"({len(messages)} messages)")
            item = self.receive(min(left, 0.5))
            if item is not None and item[0] == "data":
                messages.append(item[1])
        return messages


def client_frame(text):
    """A masked text frame (client to server)."""
    data = text.encode()
    mask = os.urandom(4)
    head = bytes([0x81])
    if len(data) < 126:
        head += bytes([0x80 | len(data)])
    elif len(data) < 65536:
        head += bytes([0x80 | 126]) + struct.pack(">H", len(data))
    else:
        head += bytes([0x80 | 127]) + struct.pack(">Q", len(data))
    return head + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(data))


class StalledClient:
    """Connects, reads the greeting and the advertisement, subscribes to ``topics`` (None:
    every advertised channel), then never reads: the server's socket to it fills up."""

    RECEIVE_BUFFER = 4096   # [B] set before connect, so the TCP window stays small

    def __init__(self, port, topics=None, host="127.0.0.1", timeout=10.0):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, self.RECEIVE_BUFFER)
        self.sock.settimeout(timeout)
        self.sock.connect((host, port))
        key = base64.b64encode(os.urandom(16)).decode()
        self.sock.sendall(
            (f"GET / HTTP/1.1\r\nHost: {host}:{port}\r\nUpgrade: websocket\r\n"
             f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n"
             f"Sec-WebSocket-Protocol: {SUBPROTOCOL}\r\n\r\n").encode())
        self._buffer = b""
        head = self._read_until(b"\r\n\r\n")
        assert b" 101 " in head.split(b"\r\n", 1)[0], head[:200]
        channels = {}
        while not channels:
            opcode, payload = self._read_frame()
            if opcode == 1:
                msg = json.loads(payload)
                if msg["op"] == "advertise":
                    channels = {c["topic"]: c["id"] for c in msg["channels"]}
        self.channels = channels
        wanted = sorted(channels) if topics is None else list(topics)
        subs = [{"id": i + 1, "channelId": channels[t]} for i, t in enumerate(wanted)]
        self.sock.sendall(client_frame(json.dumps({"op": "subscribe", "subscriptions": subs})))
        self.topics = wanted

    def _read_until(self, marker):
        while marker not in self._buffer:
            chunk = self.sock.recv(65536)
            if not chunk:
                raise ConnectionError("closed during the handshake")
            self._buffer += chunk
        head, _, self._buffer = self._buffer.partition(marker)
        return head

    def _read_exactly(self, n):
        while len(self._buffer) < n:
            chunk = self.sock.recv(65536)
            if not chunk:
                raise ConnectionError("closed")
            self._buffer += chunk
        data, self._buffer = self._buffer[:n], self._buffer[n:]
        return data

    def _read_frame(self):
        b0, b1 = self._read_exactly(2)
        length = b1 & 0x7F
        if length == 126:
            length = struct.unpack(">H", self._read_exactly(2))[0]
        elif length == 127:
            length = struct.unpack(">Q", self._read_exactly(8))[0]
        return b0 & 0x0F, self._read_exactly(length)

    def close(self):
        self.sock.close()


def rosbags_decoder(channel):
    """``decode(payload) -> rosbags message`` for an advertised channel, from its schema only."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    assert channel["encoding"] == "cdr" and channel["schemaEncoding"] == "ros2msg", channel
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(channel["schema"], channel["schemaName"]))
    name = channel["schemaName"]
    return lambda payload: store.deserialize_cdr(payload, name)


def open_fds():
    """Open file descriptors of this process (sockets included)."""
    return sorted(os.listdir("/proc/self/fd"), key=int)


def socket_count():
    count = 0
    for fd in os.listdir("/proc/self/fd"):
        try:
            if os.readlink(f"/proc/self/fd/{fd}").startswith("socket:"):
                count += 1
        except OSError:
            pass
    return count


def thread_names():
    """Python threads and OS threads (``/proc/self/task``) of this process."""
    return sorted(t.name for t in threading.enumerate()), len(os.listdir("/proc/self/task"))


def percentile(values, q):
    ordered = sorted(values)
    if not ordered:
        return float("nan")
    index = min(len(ordered) - 1, max(0, int(round(q / 100.0 * (len(ordered) - 1)))))
    return ordered[index]
