"""Measured fit of the two Foxglove WebSocket libraries for the hmi_bridge (not a test).

    python tests/hmi/compare_libraries.py sdk   # foxglove-sdk (not in requirements.lock:
                                                 # pip install foxglove-sdk==0.30.3 first)
    python tests/hmi/compare_libraries.py fw    # foxglove-websocket (the one the bridge uses)
    python tests/hmi/compare_libraries.py core  # the bridge's server built on it

For each: one channel with ``encoding: cdr`` and a ``ros2msg`` schema, raw 320-byte payloads;
a client process (this file with ``client``) subscribes and counts. Prints the server's CPU
per forwarded message (all its threads, getrusage), python / OS threads and file descriptors
before and after 20 connect/disconnect cycles, and whether logging to a client that never
reads blocks the caller. SUBPROTO=foxglove.sdk.v1 for the SDK (it speaks only that one).
docs/interface.md gives the figures and the choice.
"""

import asyncio
import json
import os
import resource
import subprocess
import sys
import threading
import time

N = 20000
SUBPROTO = os.environ.get("SUBPROTO", "foxglove.websocket.v1")
PAYLOAD = bytes(4) + bytes(range(256)) + bytes(60)  # ~320 B, like an ActuatorState
SCHEMA = (
    "std_msgs/Header header\nfloat64 x\n"
    + "=" * 80
    + "\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n"
)
CLIENT = [sys.executable, os.path.abspath(__file__), "client"]


def cpu():
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def fds():
    return len(os.listdir("/proc/self/fd"))


def start_client(port, n):
    p = subprocess.Popen(CLIENT + [str(port), str(n)], stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "SUBSCRIBED"
    return p


def bench_sdk():
    import foxglove
    from foxglove.websocket import ServerListener

    subs = threading.Event()

    class L(ServerListener):
        def on_subscribe(self, client, channel):
            subs.set()

    server = foxglove.start_server(port=0, server_listener=L(), message_backlog_size=N + 10)
    ch = foxglove.Channel(
        "/bench",
        message_encoding="cdr",
        schema=foxglove.Schema(name="pkg/msg/T", encoding="ros2msg", data=SCHEMA.encode()),
    )
    p = start_client(server.port, N)
    subs.wait(5)
    time.sleep(0.2)
    c0, t0 = cpu(), time.monotonic()
    for i in range(N):
        ch.log(PAYLOAD, log_time=i)
    out = p.communicate(timeout=60)[0]
    c1 = cpu()
    print(
        f"sdk: {N} msgs, {(c1 - c0) / N * 1e6:.1f} us CPU/msg (server process), client: "
        f"{out.strip()}"
    )
    # leak check
    th0, fd0 = threading.active_count(), fds()
    for _ in range(20):
        p = start_client(server.port, 1)
        ch.log(PAYLOAD)
        p.communicate(timeout=10)
    time.sleep(0.5)
    print(
        f"sdk: 20 reconnects: python threads {th0}->{threading.active_count()}, fds "
        f"{fd0}->{fds()}, os threads {len(os.listdir('/proc/self/task'))}"
    )
    # slow client: connect but never read
    import socket
    import base64

    s = socket.create_connection(("127.0.0.1", server.port))
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    key = base64.b64encode(os.urandom(16)).decode()
    s.sendall(
        (
            f"GET / HTTP/1.1\r\nHost: x\r\nUpgrade: websocket\r\nConnection: "
            f"Upgrade\r\nSec-WebSocket-Key: {key}\r\n"
            f"Sec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: {SUBPROTO}\r\n\r\n"
        ).encode()
    )
    time.sleep(0.3)
    import json
    import struct

    def frame(text):
        b = text.encode()
        mask = os.urandom(4)
        return (
            bytes([0x81, 0x80 | 126])
            + struct.pack(">H", len(b))
            + mask
            + bytes(c ^ mask[i % 4] for i, c in enumerate(b))
        )

    s.sendall(
        frame(json.dumps({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": ch.id()}]}))
    )
    time.sleep(0.3)
    t0 = time.monotonic()
    c0 = cpu()
    for i in range(N):
        ch.log(PAYLOAD, log_time=i)
    print(
        f"sdk: never-reading client: {N} logs took {(time.monotonic() - t0) * 1e3:.0f} ms "
        f"wall, {(cpu() - c0) / N * 1e6:.1f} us CPU/msg (did not block)"
    )
    s.close()
    ch.close()
    server.stop()


def bench_fw():
    from foxglove_websocket.server import FoxgloveServer, FoxgloveServerListener
    import logging

    loop = asyncio.new_event_loop()
    box = {}
    subs = threading.Event()

    class L(FoxgloveServerListener):
        def on_subscribe(self, server, cid):
            subs.set()

        def on_unsubscribe(self, server, cid):
            pass

    async def main():
        lg = logging.getLogger("fw")
        lg.setLevel(logging.WARNING)
        server = FoxgloveServer("127.0.0.1", 0, "bench", supported_encodings=["cdr"], logger=lg)
        server.set_listener(L())
        server.start()
        ws = await server.wait_opened()
        box["port"] = ws.sockets[0].getsockname()[1]
        box["cid"] = await server.add_channel(
            {
                "topic": "/bench",
                "encoding": "cdr",
                "schemaName": "pkg/msg/T",
                "schema": SCHEMA,
                "schemaEncoding": "ros2msg",
            }
        )
        box["server"] = server
        box["ready"].set()
        await asyncio.Event().wait()

    box["ready"] = threading.Event()
    th = threading.Thread(target=lambda: loop.run_until_complete(main()), daemon=True)
    th.start()
    box["ready"].wait(5)
    server, cid = box["server"], box["cid"]
    p = start_client(box["port"], N)
    subs.wait(5)
    time.sleep(0.2)

    async def burst():
        for i in range(N):
            await server.send_message(cid, i, PAYLOAD)

    c0 = cpu()
    asyncio.run_coroutine_threadsafe(burst(), loop).result(60)
    out = p.communicate(timeout=60)[0]
    print(
        f"foxglove-websocket: {N} msgs, {(cpu() - c0) / N * 1e6:.1f} us CPU/msg, client: "
        f"{out.strip()}"
    )
    th0, fd0 = threading.active_count(), fds()
    for _ in range(20):
        p = start_client(box["port"], 1)
        asyncio.run_coroutine_threadsafe(server.send_message(cid, 0, PAYLOAD), loop).result(5)
        p.communicate(timeout=10)
    time.sleep(0.5)
    print(
        f"foxglove-websocket: 20 reconnects: python threads "
        f"{th0}->{threading.active_count()}, fds {fd0}->{fds()}"
    )
    # never-reading client: does send_message block?
    import socket
    import base64
    import json
    import struct

    s = socket.create_connection(("127.0.0.1", box["port"]))
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    key = base64.b64encode(os.urandom(16)).decode()
    s.sendall(
        (
            f"GET / HTTP/1.1\r\nHost: x\r\nUpgrade: websocket\r\nConnection: "
            f"Upgrade\r\nSec-WebSocket-Key: {key}\r\n"
            f"Sec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: {SUBPROTO}\r\n\r\n"
        ).encode()
    )
    time.sleep(0.3)

    def frame(text):
        b = text.encode()
        mask = os.urandom(4)
        return (
            bytes([0x81, 0x80 | 126])
            + struct.pack(">H", len(b))
            + mask
            + bytes(c ^ mask[i % 4] for i, c in enumerate(b))
        )

    s.sendall(
        frame(json.dumps({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": cid}]}))
    )
    time.sleep(0.3)
    t0 = time.monotonic()
    fut = asyncio.run_coroutine_threadsafe(burst(), loop)
    try:
        fut.result(5)
        print(
            f"foxglove-websocket: never-reading client: burst done in "
            f"{(time.monotonic() - t0) * 1e3:.0f} ms"
        )
    except Exception as e:
        print(
            f"foxglove-websocket: never-reading client: send_message burst still blocked "
            f"after 5 s ({type(e).__name__}): head-of-line blocking"
        )
    s.close()


def bench_core():
    """The bridge's own server (foxglove-websocket + a bounded queue and writer per client)."""
    from pneumo_twin.hmi.channels import ChannelSpec
    from pneumo_twin.hmi.server import HmiServer

    server = HmiServer("127.0.0.1", 0, None, queue_capacity=N + 10)
    server.start()
    server.advertise(ChannelSpec("/bench", "pkg/msg/T", SCHEMA))
    p = start_client(server.port, N)
    while not server.subscribed_topics():
        time.sleep(0.01)
    c0 = cpu()
    for i in range(N):
        server.publish("/bench", PAYLOAD, i)
    out = p.communicate(timeout=60)[0]
    print(f"bridge core: {N} msgs, {(cpu() - c0) / N * 1e6:.1f} us CPU/msg, client: {out.strip()}")
    th0, fd0 = threading.active_count(), fds()
    for _ in range(20):
        p = start_client(server.port, 1)
        while not server.subscribed_topics():
            time.sleep(0.01)
        server.publish("/bench", PAYLOAD, 0)
        p.communicate(timeout=10)
    time.sleep(0.5)
    print(
        f"bridge core: 20 reconnects: python threads {th0}->{threading.active_count()}, "
        f"fds {fd0}->{fds()}"
    )
    server.queue_capacity = 1024
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from hmilib import StalledClient

    stalled = StalledClient(server.port, ["/bench"])
    time.sleep(0.3)
    t0, c0 = time.monotonic(), cpu()
    for i in range(N):
        server.publish("/bench", PAYLOAD, i)
    print(
        f"bridge core: never-reading client: {N} publishes in "
        f"{(time.monotonic() - t0) * 1e3:.0f} ms, {(cpu() - c0) / N * 1e6:.1f} us CPU/msg, "
        f"dropped {server.dropped} (counted)"
    )
    stalled.close()
    server.stop()


def run_client(port, expect):
    from websockets.sync.client import connect

    with connect(
        f"ws://127.0.0.1:{port}",
        subprotocols=[os.environ.get("SUBPROTO", "foxglove.websocket.v1")],
        max_size=None,
    ) as ws:
        chans = []
        while not chans:
            m = json.loads(ws.recv())
            if m["op"] == "advertise":
                chans = m["channels"]
        ws.send(
            json.dumps(
                {
                    "op": "subscribe",
                    "subscriptions": [{"id": i, "channelId": c["id"]} for i, c in enumerate(chans)],
                }
            )
        )
        print("SUBSCRIBED", flush=True)
        n = 0
        t0 = None
        deadline = time.monotonic() + 30
        while n < expect and time.monotonic() < deadline:
            try:
                m = ws.recv(timeout=5)
            except TimeoutError:
                break
            if isinstance(m, bytes) and m[0] == 1:
                n += 1
                t0 = t0 or time.monotonic()
        print("GOT", n, time.monotonic() - (t0 or 0), flush=True)


if __name__ == "__main__":
    if sys.argv[1] == "client":
        run_client(int(sys.argv[2]), int(sys.argv[3]))
    else:
        {"sdk": bench_sdk, "fw": bench_fw, "core": bench_core}[sys.argv[1]]()
