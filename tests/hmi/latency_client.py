"""A Foxglove WebSocket client process for the latency test (nothing of the bridge in it).

    python latency_client.py PORT PROBE_TOPIC SECONDS [TOPIC,TOPIC,...]

Subscribes to the probe and the listed topics (default: every advertised channel), prints
``SUBSCRIBED``, then for SECONDS records, for
each message on PROBE_TOPIC, its receive time minus its ``header.stamp`` (the first field of
the CDR payload after the 4-byte encapsulation header), and prints one JSON line:
``{"latencies": [s, ...], "counts": {topic: n}}``. In a process of its own, so the receiving
end competes with nothing of the test.
"""
import json
import struct
import sys
import time

from websockets.sync.client import connect


def main(port, probe, seconds, topics=None):
    counts, latencies, channels = {}, [], {}
    with connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.websocket.v1"],
                 max_size=None) as ws:
        deadline = time.monotonic() + 15
        while probe not in channels.values():
            if time.monotonic() > deadline:
                raise SystemExit(f"{probe} not advertised")
            msg = ws.recv(timeout=15)
            if isinstance(msg, str) and json.loads(msg)["op"] == "advertise":
                channels.update({c["id"]: c["topic"] for c in json.loads(msg)["channels"]})
        time.sleep(0.3)   # the rest of the advertisements
        try:
            while True:
                msg = ws.recv(timeout=0.05)
                if isinstance(msg, str) and json.loads(msg)["op"] == "advertise":
                    channels.update({c["id"]: c["topic"] for c in json.loads(msg)["channels"]})
        except TimeoutError:
            pass
        wanted = [cid for cid, topic in channels.items()
                  if topics is None or topic in topics or topic == probe]
        ws.send(json.dumps({"op": "subscribe", "subscriptions": [
            {"id": cid, "channelId": cid} for cid in wanted]}))
        print("SUBSCRIBED", flush=True)
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            try:
                msg = ws.recv(timeout=0.1)
            except TimeoutError:
                continue
            if isinstance(msg, str):
                continue
            received = time.time_ns()
            topic = channels.get(struct.unpack_from("<I", msg, 1)[0])
            counts[topic] = counts.get(topic, 0) + 1
            if topic == probe:
                little = msg[13 + 1] & 1
                sec, nanosec = struct.unpack_from("<iI" if little else ">iI", msg, 13 + 4)
                latencies.append((received - (sec * 1_000_000_000 + nanosec)) * 1e-9)
    print(json.dumps({"latencies": latencies, "counts": counts}), flush=True)


if __name__ == "__main__":
    main(int(sys.argv[1]), sys.argv[2], float(sys.argv[3]),
         set(sys.argv[4].split(",")) if len(sys.argv) > 4 else None)
