"""Test helper process: publish one msgfill.fill() message of each given type.

    python publish_all.py --prefix /t TYPE [TYPE ...]

Topic of TYPE "pkg/msg/Name" is PREFIX/pkg/Name; QoS reliable, transient local.
Prints READY once the publishers exist, MATCHED once each has a subscriber
(unless --no-wait-match), PUBLISHED after the first round. With --period it
republishes every PERIOD s. Exits 0 when stdin closes (or after --lifetime s),
2 if the subscribers did not match within --match-timeout s.
"""
from __future__ import annotations

import argparse
import os
import sys
import threading
import time

import rclpy
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from msgfill import fill, message_class

QOS = QoSProfile(
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)


def topic_of(prefix: str, type_name: str) -> str:
    pkg, *_, name = type_name.split("/")
    return f"{prefix}/{pkg}/{name}"


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--prefix", required=True)
    ap.add_argument("--no-wait-match", action="store_true")
    ap.add_argument("--match-timeout", type=float, default=10.0)
    ap.add_argument("--period", type=float, default=0.0)
    ap.add_argument("--lifetime", type=float, default=60.0)
    ap.add_argument("types", nargs="+")
    args = ap.parse_args()

    stdin_closed = threading.Event()

    def watch_stdin() -> None:
        sys.stdin.read()
        stdin_closed.set()

    threading.Thread(target=watch_stdin, daemon=True).start()

    rclpy.init()
    node = rclpy.create_node(f"pt_publish_all_{os.getpid()}")
    pubs = [
        (node.create_publisher(message_class(t), topic_of(args.prefix, t), QOS),
         fill(message_class(t)))
        for t in args.types
    ]
    print("READY", flush=True)

    if not args.no_wait_match:
        deadline = time.monotonic() + args.match_timeout
        while True:
            unmatched = [t for t, (p, _) in zip(args.types, pubs) if p.get_subscription_count() < 1]
            if not unmatched:
                break
            if time.monotonic() > deadline:
                print(f"no subscriber matched within {args.match_timeout} s: {unmatched}",
                      file=sys.stderr, flush=True)
                return 2
            time.sleep(0.02)
        print("MATCHED", flush=True)

    for pub, msg in pubs:
        pub.publish(msg)
    print("PUBLISHED", flush=True)

    end = time.monotonic() + args.lifetime
    while not stdin_closed.is_set() and time.monotonic() < end:
        stdin_closed.wait(args.period or 0.1)
        if args.period:
            for pub, msg in pubs:
                pub.publish(msg)

    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
