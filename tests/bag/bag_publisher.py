"""Test helper process: publish rounds of messages on three pneumo_msgs topics.

    python bag_publisher.py --prefix /p [--count N | --rate HZ] [--round-rate HZ]

Topics PREFIX/state (ActuatorState), PREFIX/command (ValveCommand), PREFIX/draw (SupplyDraw),
reliable, keep-all. Round k publishes one message on each topic with cycle_index = k and
header.stamp = the send time (time.time_ns()), then prints ``R k stamp_ns``. Prints READY,
MATCHED once every topic has a subscriber (exit 2 after --match-timeout s without), DONE after
--count rounds are all acknowledged. Without --count it publishes until stdin closes.
"""
from __future__ import annotations

import argparse
import os
import sys
import threading
import time

import rclpy
from rclpy.duration import Duration
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from pneumo_msgs.msg import ActuatorState, SupplyDraw, ValveCommand

QOS = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
TOPICS = (("state", ActuatorState), ("command", ValveCommand), ("draw", SupplyDraw))


def message(cls, k, stamp_ns):
    msg = cls()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 10**9)
    msg.cycle_index = k
    if cls is SupplyDraw:
        msg.unit = "unit_a"
        msg.sample_period = 0.001
        msg.cumulative_mass = [1e-6 * k, 1e-6 * k + 5e-7]
        msg.mass_flow = [float(k), float(k) + 0.5]
    elif cls is ActuatorState:
        msg.unit = "unit_a"
        msg.position = 1e-3 * k
    else:
        msg.unit = "unit_a"
        msg.command = k % 2
    return msg


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--prefix", required=True)
    ap.add_argument("--count", type=int, default=0)
    ap.add_argument("--round-rate", type=float, default=2000.0)
    ap.add_argument("--match-timeout", type=float, default=10.0)
    args = ap.parse_args()

    stdin_closed = threading.Event()

    def watch_stdin() -> None:
        sys.stdin.read()
        stdin_closed.set()

    threading.Thread(target=watch_stdin, daemon=True).start()
    rclpy.init()
    node = rclpy.create_node(f"pt_bag_publisher_{os.getpid()}")
    pubs = [(node.create_publisher(cls, f"{args.prefix}/{name}", QOS), cls)
            for name, cls in TOPICS]
    print("READY", flush=True)
    try:
        deadline = time.monotonic() + args.match_timeout
        while any(p.get_subscription_count() < 1 for p, _ in pubs):
            if time.monotonic() > deadline:
                print(f"no subscriber within {args.match_timeout} s", file=sys.stderr, flush=True)
                return 2
            time.sleep(0.01)
        print("MATCHED", flush=True)
        start = time.monotonic()
        k = 0
        while (k < args.count) if args.count else not stdin_closed.is_set():
            stamp = time.time_ns()
            for pub, cls in pubs:
                pub.publish(message(cls, k, stamp))
            print(f"R {k} {stamp}", flush=True)
            k += 1
            pause = start + k / args.round_rate - time.monotonic()
            if pause > 0:
                time.sleep(pause)
        for pub, _ in pubs:
            if not pub.wait_for_all_acked(Duration(seconds=10.0)):
                print("not acknowledged", file=sys.stderr, flush=True)
                return 3
        print("DONE", flush=True)
        stdin_closed.wait(30.0)
        return 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
