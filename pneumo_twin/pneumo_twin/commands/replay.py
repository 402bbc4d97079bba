"""``pneumo-twin replay BAG``: publish a bag's messages on their topics with the original timing.

Each topic gets a publisher of the type its schema names (``pkg/msg/Type``, imported from the
installed interfaces), with the QoS the recorded publishers offered (reliable and transient-local
when all of them were), and the recorded CDR bytes are published as they are (rclpy publishes
``bytes`` raw: no deserialisation). Message k is published at
``start + (log_time_k - log_time_first) / rate`` on the monotonic clock, where ``log_time`` is
the recorded receive time [ns since the UNIX epoch] and ``log_time_first`` that of the first
message at or after ``--start-offset``. The schedule is a deadline loop that wakes once per batch:
it sleeps to the deadline of the batch's first message, then publishes every message due within
``--batch-window`` of that wake, so a high message rate costs at most one wake per window, not
one per message (messages inside a batch go out up to one window early).

With ``--wait-for-subscribers N`` the replay starts only once every replayed topic has N matched
subscriptions (failing after ``--timeout`` s), which makes a replay into a test deterministic.
At the end it waits (bounded) until reliable subscribers acknowledged everything.

Discovery is asymmetric: a publisher may see its subscriber a little before the subscriber sees
the publisher, and a reliable subscriber gets what was published in between only later, by
retransmission. A test that needs exact order and timing from the first message therefore also
waits on its side (``subscription.get_publisher_count()``) and starts a ``--start-paused``
replay with a line on its stdin.
"""

import sys
import time

from pneumo_twin.commands.common import fail

__all__ = ["add_arguments", "run", "parse_remaps", "main"]


def add_arguments(parser):
    parser.add_argument("bag", metavar="BAG", help="bag directory or .mcap file")
    parser.add_argument("--rate", type=float, default=1.0, metavar="FACTOR",
                        help="playback speed factor (default 1: original timing)")
    parser.add_argument("--start-offset", type=float, default=0.0, metavar="S",
                        help="skip the first S seconds of the bag [s]")
    parser.add_argument("--topics", nargs="+", metavar="T", help="replay only these topics")
    parser.add_argument("--remap", action="append", default=[], metavar="FROM:=TO",
                        help="publish topic FROM on TO; repeatable")
    parser.add_argument("--wait-for-subscribers", type=int, default=0, metavar="N",
                        help="wait until every replayed topic has N subscribers (default 0)")
    parser.add_argument("--timeout", type=float, default=10.0, metavar="S",
                        help="longest wait for the subscribers, and for acknowledgements at "
                             "the end [s] (default 10)")
    parser.add_argument("--start-paused", action="store_true",
                        help="once the publishers exist (and the subscribers matched), print "
                             "PAUSED and start at the first line (Enter) on stdin")
    parser.add_argument("--batch-window", type=float, default=0.002, metavar="S",
                        help="messages due within this of a wake go out in that wake [s] "
                             "(default 0.002)")


def parse_remaps(items):
    """``["FROM:=TO", ...]`` -> ``{FROM: TO}``; fails (one line) on a malformed item."""
    remaps = {}
    for item in items:
        source, sep, target = item.partition(":=")
        if not sep or not source.startswith("/") or not target.startswith("/"):
            fail(f"--remap {item!r}: expected /FROM:=/TO (absolute topic names)")
        remaps[source] = target
    return remaps


def _lease_ns(profile):
    """The recorded liveliness lease [ns] of a profile, None when infinite or unknown."""
    from pneumo_twin.bag.metadata import INFINITE_NS

    lease = profile.get("liveliness_lease_duration")
    try:
        ns = int(lease["sec"]) * 1_000_000_000 + int(lease["nsec"])
    except (KeyError, TypeError, ValueError):
        return None
    return ns if 0 < ns < INFINITE_NS else None


def _qos(profiles, depth=1000):
    """The replay publisher's QoS: reliable and transient-local when every recorded publisher
    was, and the shortest recorded liveliness lease (a subscriber that requests a lease, like
    the twin's draw and supply subscriptions, refuses a publisher offering none)."""
    from rclpy.duration import Duration
    from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile,
                           ReliabilityPolicy)

    profiles = [p for p in profiles if isinstance(p, dict)]
    reliable = all(p.get("reliability") in ("reliable", 1) for p in profiles)
    latched = bool(profiles) and all(p.get("durability") in ("transient_local", 1)
                                     for p in profiles)
    qos = QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
    leases = [ns for ns in map(_lease_ns, profiles) if ns is not None]
    if leases:
        qos.liveliness = LivelinessPolicy.AUTOMATIC
        qos.liveliness_lease_duration = Duration(nanoseconds=min(leases))
    return qos


def _check(args):
    if not args.rate > 0:
        fail(f"--rate = {args.rate:g}: must be > 0")
    if args.start_offset < 0:
        fail(f"--start-offset = {args.start_offset:g}: must be >= 0 s")
    if args.wait_for_subscribers < 0:
        fail(f"--wait-for-subscribers = {args.wait_for_subscribers}: must be >= 0")
    if not args.timeout > 0:
        fail(f"--timeout = {args.timeout:g}: must be > 0 s")
    if not 0 <= args.batch_window <= 1:
        fail(f"--batch-window = {args.batch_window:g}: must be in [0, 1] s")


def _warn(line):
    print(f"pneumo-twin: warning: {line}", file=sys.stderr)


def run(args):
    _check(args)
    remaps = parse_remaps(args.remap)
    from pneumo_twin.bag.msgdef import MessageDefinitionError, import_message_type
    from pneumo_twin.bag.reader import BagError, BagReader

    try:
        reader = BagReader(args.bag)
    except BagError as error:
        fail(error)
    first_time = None
    for message in reader.messages():  # pass 1: topics, types, start; every chunk checked
        first_time = message.log_time if first_time is None else min(first_time,
                                                                     message.log_time)
    for problem in reader.problems:
        _warn(problem)
    topics = dict(reader.topics)
    if args.topics:
        missing = [t for t in args.topics if t not in topics]
        for name in missing:
            _warn(f"{args.bag}: no readable topic {name}")
        topics = {name: info for name, info in topics.items() if name in args.topics}
    if not topics or first_time is None:
        fail(f"{args.bag}: nothing to replay")

    import rclpy
    from rclpy.duration import Duration

    context = rclpy.Context()
    rclpy.init(args=[], context=context)
    node = None
    try:
        node = rclpy.create_node("pneumo_twin_replay", context=context,
                                 start_parameter_services=False)
        publishers = {}
        for name, info in topics.items():
            try:
                msg_type = import_message_type(info.type)
            except MessageDefinitionError as error:
                _warn(f"not replaying {name}: {error}")
                continue
            publishers[name] = node.create_publisher(msg_type, remaps.get(name, name),
                                                     _qos(info.offered_qos_profiles))
        if not publishers:
            fail(f"{args.bag}: no topic with an installed type to replay")
        _wait_for_subscribers(publishers, args.wait_for_subscribers, args.timeout, context)
        if args.start_paused:
            print("PAUSED", flush=True)
            sys.stdin.readline()
        sent = _play(reader, publishers, first_time + int(args.start_offset * 1e9), args.rate,
                     args.batch_window, context)
        unacked = [remaps.get(name, name) for name, pub in publishers.items()
                   if not pub.wait_for_all_acked(Duration(seconds=args.timeout))]
        if unacked:
            _warn(f"not acknowledged within {args.timeout:g} s on {', '.join(unacked)}")
        print(f"replayed {sum(sent.values())} message(s) on {len(publishers)} topic(s) from "
              f"{args.bag} at rate {args.rate:g}", flush=True)
    finally:
        if node is not None:
            node.destroy_node()
        context.try_shutdown()
    return 0


def _wait_for_subscribers(publishers, count, timeout, context):
    if count <= 0:
        return
    deadline = time.monotonic() + timeout
    while True:
        short = {name: pub.get_subscription_count() for name, pub in publishers.items()
                 if pub.get_subscription_count() < count}
        if not short:
            return
        if time.monotonic() > deadline or not context.ok():
            detail = ", ".join(f"{pub.topic_name} has {n}" for name, n in short.items()
                               for pub in [publishers[name]])
            fail(f"subscribers did not match within {timeout:g} s (need {count}: {detail})",
                 code=1)
        time.sleep(0.01)


def _play(reader, publishers, start_ns, rate, window, context):
    """Publish the messages at or after ``start_ns`` on schedule; returns counts per topic."""
    sent = dict.fromkeys(publishers, 0)
    origin_bag, origin_wall = None, None
    for message in reader.messages(topics=publishers):
        if message.log_time < start_ns:
            continue
        if origin_bag is None:
            origin_bag, origin_wall = message.log_time, time.monotonic()
        due = origin_wall + (message.log_time - origin_bag) / 1e9 / rate
        delay = due - time.monotonic()
        if delay > window:  # a new batch: sleep to its first deadline, watching for shutdown
            while delay > 0:
                time.sleep(min(delay, 0.1))
                if not context.ok():
                    return sent
                delay = due - time.monotonic()
        publishers[message.topic].publish(message.data)
        sent[message.topic] += 1
    return sent


def main(argv=None):
    """``python -m pneumo_twin.commands.replay ...``: the same as ``pneumo-twin replay ...``."""
    from pneumo_twin.cli import main as cli_main

    return cli_main(["replay", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":
    sys.exit(main())
