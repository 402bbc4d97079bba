"""An observer of a plant across hosts, run in one of the test's namespaces.

Prints one JSON line per ``/diagnostics`` status of the compressor
(``{"t": monotonic [s], "level": int, "message": str, "values": {...}}``), so the test sees
what the compressor says as it says it, and ``{"t": ..., "publishers": {topic: count}}`` for
every draw topic of the plant (the graph of its ROS domain) whenever a count changes. Exits on
SIGINT or SIGTERM.

Usage: python observer.py CONFIG
"""
from __future__ import annotations

import json
import signal
import sys
import threading
import time


def main():
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray

    from pneumo_twin.config import load_plant
    from pneumo_twin.nodes import interface

    plant = load_plant(sys.argv[1])
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    rclpy.init(signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    node = rclpy.create_node("hosts_observer")

    def on_diagnostics(msg):
        for status in msg.status:
            if status.name != "pneumo_twin/plant/compressor":
                continue
            level = status.level[0] if isinstance(status.level, bytes) else int(status.level)
            print(json.dumps({"t": time.monotonic(), "level": level, "message": status.message,
                              "values": {kv.key: kv.value for kv in status.values}}),
                  flush=True)

    node.create_subscription(DiagnosticArray, interface.DIAGNOSTICS_TOPIC, on_diagnostics,
                             interface.DIAGNOSTICS_QOS)
    topics = [interface.supply_draw_topic(m.name, u.name) for m, u in plant.units()]
    print(json.dumps({"ready": time.monotonic()}), flush=True)
    counts = None
    while not stop.is_set():
        rclpy.spin_once(node, timeout_sec=0.1)
        now = {t: node.count_publishers(t) for t in topics}
        if now != counts:
            counts = now
            print(json.dumps({"t": time.monotonic(), "publishers": counts}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
