"""The HMI bridge's server: Foxglove WebSocket protocol and dashboard, on a thread of their own.

The protocol (``foxglove.websocket.v1``: serverInfo, advertise / unadvertise, subscribe /
unsubscribe, binary message data) is the ``foxglove-websocket`` package's ``FoxgloveServer``,
run on an asyncio loop in a daemon thread. Two things are added to it:

- every client has its own bounded queue (:class:`ClientQueue`) and writer task: ``publish``
  (called from any thread, typically the ROS callback) only appends to the queues of the
  clients subscribed to the topic and never waits, and a client that reads slowly or not at
  all drops its oldest messages (counted) without delaying the others (the library alone
  sends to the clients one after the other and waits for each);
- topics whose publishers are transient local (``ChannelSpec.latched``) keep their last
  ``history_depth`` messages, sent to each new subscriber first, as DDS does for a late
  subscriber.

``on_subscriptions_changed`` is called (from the loop thread) whenever the set of topics that
some client subscribes to changes, so that the ROS side subscribes to exactly those.

Offers: HmiServer, ClientStats, SUBPROTOCOL.
"""

from __future__ import annotations

import asyncio
import json
import logging
import socket
import struct
import threading
import warnings
from collections import deque
from dataclasses import dataclass

from pneumo_twin.hmi.client_queue import ClientQueue
from pneumo_twin.hmi.dashboard import DashboardHttp

with warnings.catch_warnings():   # the package uses websockets' legacy server API
    warnings.simplefilter("ignore", DeprecationWarning)
    from foxglove_websocket.server import FoxgloveServer, FoxgloveServerListener
    from foxglove_websocket.types import Channel, ChannelId
    from websockets.exceptions import ConnectionClosed

__all__ = ["HmiServer", "ClientStats", "SUBPROTOCOL"]

SUBPROTOCOL = "foxglove.websocket.v1"
_MESSAGE_DATA = struct.Struct("<BIQ")   # opcode 1, subscription id, timestamp [ns]
START_TIMEOUT = 10.0   # [s] for the loop thread to bind its sockets
STOP_TIMEOUT = 5.0     # [s] for it to close them and end
DEFAULT_SEND_BUFFER = 131072   # [B] SO_SNDBUF of a client socket (Linux doubles it)


@dataclass(frozen=True)
class ClientStats:
    """One connected client: ``id`` (1, 2, ... in order of connection), ``address``,
    ``subscriptions`` (channels), ``queued`` / ``sent`` / ``dropped`` [messages]."""

    id: int
    address: str
    subscriptions: int
    queued: int
    sent: int
    dropped: int


class _Client:
    def __init__(self, number, connection, capacity):
        self.number = number
        self.connection = connection
        self.queue = ClientQueue(capacity)
        self.wake = asyncio.Event()
        self.state = None          # the library's ClientState, once it made it
        self.control = deque()     # JSON messages (advertise, ...), sent before any data
        self.sent = 0
        self.writer = None


class _Listener(FoxgloveServerListener):
    def __init__(self, owner):
        self.owner = owner

    def on_subscribe(self, server, channel_id):
        self.owner._subscribed_changed(channel_id, True)

    def on_unsubscribe(self, server, channel_id):
        self.owner._subscribed_changed(channel_id, False)


class _Server(FoxgloveServer):
    """``FoxgloveServer`` whose per-client sends go through the owner's queues."""

    def __init__(self, owner, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._owner = owner

    async def _handle_connection(self, connection, path=None):
        client = self._owner._connected(connection)
        try:
            await super()._handle_connection(connection, path)
        finally:
            self._owner._disconnected(client)

    async def _handle_client_text_message(self, client, message):
        await super()._handle_client_text_message(client, message)
        if message.get("op") == "subscribe":
            self._owner._replay_history(client, message.get("subscriptions", []))

    async def add_channel(self, channel):
        """Add a channel; advertise it to every client without waiting for any of them."""
        channel_id = self._next_channel_id
        self._next_channel_id = ChannelId(channel_id + 1)
        full = Channel(id=channel_id, **channel)
        self._channels[channel_id] = full
        for client in self._clients:
            self._owner._control(client.connection, {"op": "advertise", "channels": [full]})
        return channel_id

    async def remove_channel(self, channel_id):
        """Remove a channel and its subscriptions; unadvertise it without waiting."""
        self._channels.pop(channel_id, None)
        for client in self._clients:
            client.remove_channel(channel_id)
            self._owner._control(client.connection,
                                 {"op": "unadvertise", "channelIds": [channel_id]})


class HmiServer:
    """The Foxglove WebSocket server of the HMI bridge (and the dashboard's HTTP server).

    Parameters
    ----------
    host : str
        Address to listen on (``0.0.0.0``: every interface).
    port : int
        WebSocket port; 0: any free port (``port`` tells which after :meth:`start`).
    http_port : int or None
        Dashboard HTTP port (0: any free port); None: no dashboard.
    queue_capacity : int
        Per-client queue [messages]: the oldest is dropped when full.
    history_depth : int
        Messages kept per latched topic for new subscribers [messages].
    send_buffer : int
        Kernel send buffer of each client's socket [B] (``SO_SNDBUF``; 0: the system's
        autotuned one, up to megabytes). Together with the queue it bounds how old the data a
        slow client receives can be: beyond both, messages are dropped.
    name : str
        Server name in ``serverInfo``.
    """

    def __init__(self, host="127.0.0.1", port=8765, http_port=None, *, queue_capacity=1024,
                 history_depth=100, send_buffer=DEFAULT_SEND_BUFFER, name="pneumo-twin"):
        if int(queue_capacity) < 1:
            raise ValueError(f"queue_capacity = {queue_capacity}: must be >= 1 [messages]")
        self.host = host
        self.port = int(port)
        self.http_port = None if http_port is None else int(http_port)
        self.queue_capacity = int(queue_capacity)
        self.history_depth = int(history_depth)
        self.send_buffer = int(send_buffer)
        self.name = name
        self.on_subscriptions_changed = None
        self._loop = None
        self._thread = None
        self._server = None
        self._http = None
        self._clients = {}          # connection -> _Client (replaced whole, read by any thread)
        self._next_client = 1
        self._lock = threading.Lock()
        self._specs = {}            # topic -> ChannelSpec
        self._ids = {}              # topic -> channel id
        self._topics = {}           # channel id -> topic
        self._subscribed = set()    # channel ids some client subscribes to
        self._history = {}          # topic -> deque of (log_time, data), latched topics
        self.dropped_closed = 0     # messages dropped by clients since gone
        self.published = 0
        self._started = threading.Event()
        self._start_error = None

    # -- life ------------------------------------------------------------------------------

    def start(self):
        """Start the loop thread and bind the sockets; return ``(port, http_port)``.

        Raises
        ------
        OSError
            When a port cannot be bound (in use, not permitted).
        """
        self._thread = threading.Thread(target=self._run, name="hmi-server", daemon=True)
        self._thread.start()
        if not self._started.wait(START_TIMEOUT):
            raise OSError(f"HMI server did not start within {START_TIMEOUT:g} s")
        if self._start_error is not None:
            self._thread.join(STOP_TIMEOUT)
            raise self._start_error
        return self.port, self.http_port

    def _run(self):
        loop = asyncio.new_event_loop()
        asyncio.set_event_loop(loop)
        self._loop = loop
        try:
            loop.run_until_complete(self._open())
        except OSError as error:
            self._start_error = error
            self._started.set()
            loop.run_until_complete(self._close())
            loop.run_until_complete(loop.shutdown_default_executor())
            loop.close()
            return
        self._started.set()
        try:
            loop.run_forever()
        finally:
            loop.run_until_complete(self._close())
            pending = [t for t in asyncio.all_tasks(loop) if not t.done()]
            for task in pending:
                task.cancel()
            loop.run_until_complete(asyncio.gather(*pending, return_exceptions=True))
            loop.run_until_complete(loop.shutdown_asyncgens())
            loop.run_until_complete(loop.shutdown_default_executor())   # getaddrinfo's thread
            loop.close()

    async def _open(self):
        logger = logging.getLogger("pneumo_twin.hmi")
        logger.addHandler(logging.NullHandler())
        logger.propagate = False
        self._server = _Server(self, self.host, self.port, self.name,
                               supported_encodings=["cdr"], logger=logger,
                               server_kwargs={"compression": None, "max_size": 1 << 20,
                                              # no keepalive ping: it would write beside
                                              # the writer task (one writer per connection)
                                              "ping_interval": None})
        self._server.set_listener(_Listener(self))
        self._server.start()
        opened = asyncio.ensure_future(self._server.wait_opened())
        done, _ = await asyncio.wait([opened, self._server._task], timeout=START_TIMEOUT,
                                     return_when=asyncio.FIRST_COMPLETED)
        if opened not in done:
            opened.cancel()
            if self._server._task.done() and self._server._task.exception() is not None:
                raise self._server._task.exception()
            raise OSError(f"cannot listen on {self.host}:{self.port}")
        websocket_server = opened.result()
        self.port = websocket_server.sockets[0].getsockname()[1]
        if self.http_port is not None:
            self._http = DashboardHttp(self.port)
            self.http_port = await self._http.start(self.host, self.http_port)

    async def _close(self):
        if self._http is not None:
            await self._http.close()
        if self._server is not None and hasattr(self._server, "_task"):
            self._server.close()
            try:
                await self._server.wait_closed()
            except OSError:      # it never listened (the error went to start())
                pass

    def stop(self):
        """Close every connection and both sockets, end the thread (idempotent)."""
        if self._thread is None:
            return
        if self._loop is not None and self._thread.is_alive():
            self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(STOP_TIMEOUT)
        self._thread = None

    @property
    def running(self):
        return self._thread is not None and self._thread.is_alive()

    # -- channels (any thread) ----------------------------------------------------------------

    def advertise(self, spec):
        """Offer ``spec`` (a ``ChannelSpec``) to every client, now and on connection."""
        with self._lock:
            if spec.topic in self._specs:
                return
            self._specs[spec.topic] = spec
            if spec.latched:
                self._history[spec.topic] = deque(maxlen=self.history_depth)
        channel_id = self._call(self._server.add_channel(spec.advertisement()))
        with self._lock:
            self._ids[spec.topic] = channel_id
            self._topics[channel_id] = spec.topic

    def unadvertise(self, topic):
        """Withdraw ``topic`` (its subscriptions end)."""
        with self._lock:
            if self._specs.pop(topic, None) is None:
                return
            channel_id = self._ids.pop(topic, None)
            self._topics.pop(channel_id, None)
            self._history.pop(topic, None)
        if channel_id is not None:
            self._call(self._server.remove_channel(channel_id))
            self._subscribed_changed(channel_id, False)

    def advertised(self):
        """``{topic: ChannelSpec}`` of the advertised topics."""
        with self._lock:
            return dict(self._specs)

    def subscribed_topics(self):
        """Topics some client subscribes to (and latched topics, whose history is kept)."""
        with self._lock:
            topics = {self._topics[c] for c in self._subscribed if c in self._topics}
            return topics | set(self._history)

    def _call(self, coroutine, timeout=STOP_TIMEOUT):
        return asyncio.run_coroutine_threadsafe(coroutine, self._loop).result(timeout)

    # -- data (any thread) ------------------------------------------------------------------

    def publish(self, topic, data, log_time_ns):
        """Queue one serialised message for every client subscribed to ``topic``; never waits.

        Parameters
        ----------
        topic : str
        data : bytes
            The CDR payload, as received from DDS.
        log_time_ns : int
            Its timestamp [ns since the UNIX epoch] (the bridge's receive time).

        Returns
        -------
        int
            Clients it was queued for.
        """
        channel_id = self._ids.get(topic)
        if channel_id is None:
            return 0
        history = self._history.get(topic)
        if history is not None:
            history.append((log_time_ns, data))
        self.published += 1
        queued = 0
        for client in self._clients.values():
            state = client.state
            if state is None:
                continue
            subscription = state.subscriptions_by_channel.get(channel_id)
            if subscription is None:
                continue
            if client.queue.put((subscription, log_time_ns, data)):
                self._loop.call_soon_threadsafe(client.wake.set)
            queued += 1
        return queued

    def client_stats(self):
        """``ClientStats`` of every connected client, in order of connection."""
        stats = []
        for client in sorted(self._clients.values(), key=lambda c: c.number):
            state = client.state
            address = client.connection.remote_address
            stats.append(ClientStats(
                client.number, f"{address[0]}:{address[1]}" if address else "?",
                len(state.subscriptions) if state is not None else 0, len(client.queue),
                client.sent, client.queue.dropped))
        return stats

    @property
    def dropped(self):
        """Messages dropped so far for slow clients, connected or gone [messages]."""
        return self.dropped_closed + sum(c.queue.dropped for c in self._clients.values())

    # -- loop thread ------------------------------------------------------------------------

    def _connected(self, connection):
        sock = connection.transport.get_extra_info("socket")
        if self.send_buffer > 0 and sock is not None:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, self.send_buffer)
        client = _Client(self._next_client, connection, self.queue_capacity)
        self._next_client += 1
        client.writer = asyncio.ensure_future(self._write(client))
        self._clients = {**self._clients, connection: client}
        return client

    def _disconnected(self, client):
        clients = dict(self._clients)
        clients.pop(client.connection, None)
        self._clients = clients
        self.dropped_closed += client.queue.dropped
        client.writer.cancel()

    async def _write(self, client):
        """Send the client's queue, in order, waiting for its socket (backpressure)."""
        connection = client.connection
        queue = client.queue
        try:
            while client.state is None:    # the library registers the client first
                client.state = next((s for s in self._server._clients
                                     if s.connection is connection), None)
                if client.state is None:
                    await asyncio.sleep(0.005)
            while True:
                if client.control:
                    await connection.send(json.dumps(client.control.popleft(),
                                                     separators=(",", ":")))
                    continue
                item = queue.take()
                if item is None:
                    client.wake.clear()
                    item = queue.take()
                    if item is None:
                        await client.wake.wait()
                        continue
                subscription, log_time, data = item
                await connection.send(_MESSAGE_DATA.pack(1, subscription, log_time) + data)
                client.sent += 1
        except ConnectionClosed:
            pass

    def _control(self, connection, message):
        """Send a JSON message to one client through its writer (a slow client delays only
        itself; the writer is the only task that writes to the connection)."""
        client = self._clients.get(connection)
        if client is None:
            return
        client.control.append(message)
        client.wake.set()

    def _replay_history(self, state, subscriptions):
        client = self._clients.get(state.connection)
        if client is None:
            return
        for entry in subscriptions:
            topic = self._topics.get(entry.get("channelId"))
            history = self._history.get(topic)
            if not history:
                continue
            for log_time, data in list(history):
                client.queue.put((entry["id"], log_time, data))
            client.wake.set()

    def _subscribed_changed(self, channel_id, subscribed):
        with self._lock:
            before = set(self._subscribed)
            if subscribed:
                self._subscribed.add(channel_id)
            else:
                self._subscribed.discard(channel_id)
            changed = before != self._subscribed
        callback = self.on_subscriptions_changed
        if changed and callback is not None:
            callback()
