"""The HMI bridge core without ROS: queues, the Foxglove WebSocket server, the dashboard's HTTP.

Clients are ``hmilib``'s (the documented protocol, no bridge code); payloads are arbitrary
bytes here (the CDR round trip against DDS is in test_hmi_plant.py).
"""
from __future__ import annotations

import random
import re
import threading
import time
import urllib.error
import urllib.request
from collections import deque

import pytest
from hmilib import (FoxgloveClient, StalledClient, open_fds, socket_count, thread_names)

from pneumo_twin.hmi.channels import ChannelSpec
from pneumo_twin.hmi.client_queue import ClientQueue
from pneumo_twin.hmi.dashboard import STATIC_DIR, STATIC_FILES
from pneumo_twin.hmi.server import HmiServer

pytestmark = pytest.mark.timeout(60)

SCHEMA = "std_msgs/Header header\nfloat64 value\n" + "=" * 80 + \
    "\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n"


def spec(topic, latched=False):
    return ChannelSpec(topic, "test_msgs/msg/Value", SCHEMA, latched)


def payload(i, size=64):
    return i.to_bytes(4, "little") + bytes((i + k) % 256 for k in range(size - 4))


@pytest.fixture
def server():
    srv = HmiServer("127.0.0.1", 0, None, queue_capacity=64, history_depth=3)
    srv.start()
    yield srv
    srv.stop()


def wait_until(predicate, timeout, what):
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            pytest.fail(f"timed out after {timeout:g} s waiting for {what}", pytrace=False)
        time.sleep(0.01)


# --- ClientQueue ---------------------------------------------------------------------------

@pytest.mark.parametrize("seed", range(40))
def test_client_queue_drops_the_oldest_and_accounts_for_every_item(seed):
    rng = random.Random(seed)
    capacity = rng.randint(1, 40)
    queue = ClientQueue(capacity)
    model = deque(maxlen=capacity)
    taken, model_dropped, counter = [], 0, 0
    for _ in range(rng.randint(50, 600)):
        if rng.random() < rng.choice((0.3, 0.6, 0.9)):
            was_empty = queue.put(counter)
            assert was_empty == (len(model) == 0)
            if len(model) == capacity:
                model_dropped += 1
            model.append(counter)
            counter += 1
        else:
            item = queue.take()
            expected = model.popleft() if model else None
            assert item == expected
            if item is not None:
                taken.append(item)
        assert len(queue) == len(model) <= capacity
        assert queue.enqueued == queue.dropped + queue.taken + len(queue)
    assert queue.dropped == model_dropped
    assert taken == sorted(taken)          # FIFO: what is taken keeps the order it was put in


def test_client_queue_between_threads_loses_nothing_but_the_counted_drops():
    queue = ClientQueue(100)
    n = 50_000
    received = []
    done = threading.Event()

    def consume():
        while not (done.is_set() and len(queue) == 0):
            item = queue.take()
            if item is not None:
                received.append(item)

    consumer = threading.Thread(target=consume)
    consumer.start()
    for i in range(n):
        queue.put(i)
    done.set()
    consumer.join(30)
    assert queue.enqueued == n
    assert len(received) + queue.dropped == n
    assert received == sorted(received) and len(set(received)) == len(received)


def test_client_queue_refuses_a_capacity_below_one():
    with pytest.raises(ValueError, match="capacity = 0"):
        ClientQueue(0)


# --- the server ------------------------------------------------------------------------------

def test_channels_advertised_forwarded_only_when_subscribed_and_withdrawn(server):
    changes = []
    server.on_subscriptions_changed = lambda: changes.append(server.subscribed_topics())
    server.advertise(spec("/a"))
    server.advertise(spec("/b"))
    with FoxgloveClient(server.port) as client:
        channels = client.wait_for_topics(["/a", "/b"])
        assert client.server_info["name"] == "pneumo-twin"
        for channel in channels.values():
            assert (channel["encoding"], channel["schemaEncoding"]) == ("cdr", "ros2msg")
            assert (channel["schemaName"], channel["schema"]) == ("test_msgs/msg/Value", SCHEMA)
        assert server.publish("/a", payload(0), 1) == 0      # nobody subscribed: not queued
        client.subscribe(["/a"])
        wait_until(lambda: server.subscribed_topics() == {"/a"}, 5, "the subscription")
        assert changes and changes[-1] == {"/a"}
        for i in range(1, 61):   # fewer than the queue holds: none dropped
            server.publish("/a", payload(i), 1000 + i)
            server.publish("/b", payload(i), 1000 + i)        # not subscribed: never sent
        got = client.collect(lambda m: len(m) >= 60, 10, "60 messages on /a")
        assert [m[0] for m in got] == ["/a"] * 60
        assert [m[2] for m in got] == [payload(i) for i in range(1, 61)]
        assert [m[1] for m in got] == [1000 + i for i in range(1, 61)]
        # a topic appearing later is advertised to the connected client
        server.advertise(spec("/c"))
        client.wait_for_topics(["/c"])
        # a withdrawn topic is unadvertised and its subscription ends
        a_id = channels["/a"]["id"]
        server.unadvertise("/a")
        wait_until(lambda: (client.receive(0.05), a_id in client.unadvertised)[1], 5,
                   "the unadvertisement of /a")
        assert server.subscribed_topics() == set()
        assert server.publish("/a", payload(0), 1) == 0
        assert set(client.by_topic()) == {"/b", "/c"}


def test_a_stalled_client_drops_its_oldest_messages_and_delays_nobody(server):
    server.advertise(spec("/fast"))
    n, size = 4000, 2048
    with FoxgloveClient(server.port) as reader:
        reader.wait_for_topics(["/fast"])
        stalled = StalledClient(server.port, ["/fast"])
        reader.subscribe(["/fast"])
        wait_until(lambda: sum(c.subscriptions for c in server.client_stats()) == 2, 5,
                   "both subscriptions")
        received = []
        stop = threading.Event()

        def read():
            while not stop.is_set():
                item = reader.receive(0.1)
                if item is not None and item[0] == "data":
                    received.append(item[1])

        thread = threading.Thread(target=read)
        thread.start()
        worst_call = 0.0
        for i in range(n):
            start = time.perf_counter()
            server.publish("/fast", payload(i, size), i)
            worst_call = max(worst_call, time.perf_counter() - start)
            if i % 32 == 31:   # pace the producer to the reading client, not to the stalled one
                wait_until(lambda i=i: len(received) >= i - 32, 10, "the reading client")
        wait_until(lambda: len(received) == n, 10, "every message at the reading client")
        stop.set()
        thread.join(5)
        stats = {c.id: c for c in server.client_stats()}
        stalled_stats = min(stats.values(), key=lambda c: c.sent)
        reader_stats = max(stats.values(), key=lambda c: c.sent)
        stalled.close()
    # the reading client got everything, in order; the stalled one lost its oldest messages
    assert [int.from_bytes(m[2][:4], "little") for m in received] == list(range(n))
    assert reader_stats.dropped == 0
    assert stalled_stats.dropped > n // 2
    # every message is dropped, sent, queued, or the one the writer is sending
    accounted = stalled_stats.dropped + stalled_stats.sent + stalled_stats.queued
    assert n - 1 <= accounted <= n
    assert stalled_stats.queued <= server.queue_capacity
    assert server.dropped >= stalled_stats.dropped
    # publish() only appends to queues: a full socket never made it wait
    assert worst_call < 0.5, f"a publish() call took {worst_call * 1e3:.0f} ms"


def test_a_latched_topic_replays_its_last_messages_to_a_new_subscriber(server):
    server.advertise(spec("/latched", latched=True))
    assert "/latched" in server.subscribed_topics()   # its history is kept with no client
    for i in range(5):
        server.publish("/latched", payload(i), i)
    with FoxgloveClient(server.port) as client:
        client.wait_for_topics(["/latched"])
        client.subscribe(["/latched"])
        got = client.collect(lambda m: len(m) >= 3, 5, "the history")
        server.publish("/latched", payload(5), 5)
        got += client.collect(lambda m: len(m) >= 1, 5, "the live message")
    # history depth 3: the last three, then the live one
    assert [m[1] for m in got] == [2, 3, 4, 5]


def test_twenty_connections_leave_no_thread_and_no_socket_behind(server):
    server.advertise(spec("/t"))

    def cycle(k):
        with FoxgloveClient(server.port) as client:
            client.wait_for_topics(["/t"])
            client.subscribe(["/t"])
            wait_until(lambda: server.subscribed_topics() == {"/t"}, 5, "the subscription")
            server.publish("/t", payload(k), k)
            assert client.collect(lambda m: m, 5, "one message")[0][2] == payload(k)
        wait_until(lambda: not server.client_stats(), 5, "the server to drop the client")

    cycle(0)                      # first connection: lazy imports, loop warm-up
    threads, fds, sockets = thread_names(), open_fds(), socket_count()
    for k in range(1, 21):
        cycle(k)
    wait_until(lambda: (thread_names(), socket_count()) == (threads, sockets), 5,
               "threads and sockets back to their count")
    assert open_fds() == fds
    assert server.subscribed_topics() == set()


def test_stop_ends_the_thread_and_closes_both_ports():
    before = thread_names()
    srv = HmiServer("127.0.0.1", 0, 0)
    port, http_port = srv.start()
    assert srv.running and port and http_port
    srv.stop()
    assert not srv.running
    # no thread of the server left (a thread of an earlier test may still be ending)
    wait_until(lambda: thread_names()[0] == before[0] and thread_names()[1] <= before[1], 5,
               "the server's threads to end")
    for p in (port, http_port):
        with pytest.raises(OSError):
            urllib.request.urlopen(f"http://127.0.0.1:{p}/", timeout=2)


@pytest.mark.parametrize("which", ["websocket", "http"])
def test_a_port_in_use_is_refused_with_an_os_error_and_nothing_left_open(which):
    import socket

    taken = socket.socket()
    taken.bind(("127.0.0.1", 0))
    taken.listen()
    port = taken.getsockname()[1]
    before = (thread_names()[0], socket_count())
    other = HmiServer("127.0.0.1", port if which == "websocket" else 0,
                      port if which == "http" else 0)
    with pytest.raises(OSError, match="address already in use"):
        other.start()
    other.stop()
    taken.close()
    # the same threads; the sockets of before less the one this test took
    wait_until(lambda: thread_names()[0] == before[0] and socket_count() == before[1] - 1, 5,
               "the failed server's thread and sockets to go")


# --- the dashboard's HTTP server ------------------------------------------------------------

@pytest.fixture
def dashboard():
    srv = HmiServer("127.0.0.1", 0, 0)
    srv.start()
    yield srv
    srv.stop()


def test_dashboard_files_are_served_with_the_websocket_port(dashboard):
    base = f"http://127.0.0.1:{dashboard.http_port}"
    with urllib.request.urlopen(base + "/", timeout=5) as response:
        page = response.read().decode()
        assert response.headers["Content-Type"].startswith("text/html")
    assert f'name="pneumo-ws-port" content="{dashboard.port}"' in page
    for path, (name, content_type) in STATIC_FILES.items():
        with urllib.request.urlopen(base + path + "?v=1", timeout=5) as response:
            assert response.status == 200
            assert response.headers["Content-Type"] == content_type
            body = response.read()
        if name != "index.html":
            assert body == (STATIC_DIR / name).read_bytes()
    with pytest.raises(urllib.error.HTTPError) as missing:
        urllib.request.urlopen(base + "/../setup.py", timeout=5)
    assert missing.value.code == 404
    with pytest.raises(urllib.error.HTTPError) as post:
        urllib.request.urlopen(urllib.request.Request(base + "/", data=b"x"), timeout=5)
    assert post.value.code == 405


def test_dashboard_fetches_nothing_from_another_host():
    """Every script, style sheet and link of the page is one of the served files."""
    page = (STATIC_DIR / "index.html").read_text()
    referenced = set(re.findall(r'(?:src|href)="([^"]+)"', page))
    assert referenced == {name for name, _ in STATIC_FILES.values()} - {"index.html"}
    for name, _ in STATIC_FILES.values():
        text = (STATIC_DIR / name).read_text()
        urls = set(re.findall(r"(?:https?|ftp)://[^\s\"')]+", text))
        # the SVG namespace is a name, never fetched (ws:// is the bridge on the page's host)
        assert urls <= {"http://www.w3.org/2000/svg"}, (name, urls)
        assert "@import" not in text and "fetch(" not in text and "XMLHttpRequest" not in text
