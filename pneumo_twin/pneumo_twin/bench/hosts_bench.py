"""Publish-to-receive latency of the twin's coupling messages across hosts, beside one host.

Offers: ``run(format="table" | "json")``, ``trial``, ``main`` (the publisher and subscriber
roles, run inside the namespaces).

Method
------
Two hosts are two network namespaces joined by a bridge (``bench.netns.HostNetwork``: root
needed). A publisher process sends ``SupplyDraw`` messages (10 samples each, as an actuator at
``draw_rate`` 50 Hz and a 2 ms coupling interval sends them) at ``DRAW_RATE`` and
``CycleReport`` messages at ``REPORT_RATE``, with the twin's QoS (``nodes.interface``); a
subscriber process takes them in the twin's executor (``nodes.runtime.make_executor``). Each
message carries its publication time (wall clock, read just before ``publish``) in its stamp;
the subscriber subtracts it from the wall clock in its callback. Both processes run on this
computer, so they read the same clock: the figure is free of clock skew.

Three placements, each in one run: publisher and subscriber in two hosts (UDPv4 over the
veth links and the bridge); in one host over UDPv4 (its loopback); in one host with Fast DDS's
default transports (shared memory between the processes). The namespaces share ``/dev/shm``, so
the cross-host run is restricted to UDPv4 (``FASTDDS_BUILTIN_TRANSPORTS=UDPv4``), as between
computers. Reported per placement and message: messages received of sent, p50, p99 and the
largest latency [ms]. The machine is shared: the tail (p99, max) holds the other work's
preemptions. About 25 s.

Run as ``pneumo-twin bench hosts [--format json]``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

__all__ = ["run", "trial", "main", "DRAW_RATE", "REPORT_RATE", "DURATION"]

DRAW_RATE = 100.0      # [Hz] SupplyDraw messages (one unit at 50 Hz: two units' worth)
REPORT_RATE = 20.0     # [Hz] CycleReport messages (far more than a unit's cycles)
DURATION = 4.0         # [s] of publishing per placement
DRAW_SAMPLES = 10      # samples per SupplyDraw (50 Hz at a 2 ms coupling interval)
MATCH_TIMEOUT = 20.0   # [s] for the two processes to discover each other
SETTLE = 0.5           # [s] after the match before the first message (both sides matched)
TOPIC_PREFIX = "/pneumo_bench_hosts"
PLACEMENTS = (
    ("two hosts, UDPv4", "across", {"FASTDDS_BUILTIN_TRANSPORTS": "UDPv4"}),
    ("one host, UDPv4 loopback", "same", {"FASTDDS_BUILTIN_TRANSPORTS": "UDPv4"}),
    ("one host, shared memory", "same", {}),
)


def _stamp_now(header):
    ns = time.time_ns()
    header.stamp.sec, header.stamp.nanosec = divmod(ns, 1_000_000_000)


def _publisher(count_draw, count_report):
    import rclpy

    from pneumo_msgs.msg import CycleReport, SupplyDraw
    from pneumo_twin.nodes import interface

    rclpy.init()
    node = rclpy.create_node("bench_hosts_publisher")
    draw_pub = node.create_publisher(SupplyDraw, f"{TOPIC_PREFIX}/supply_draw",
                                     interface.DRAW_QOS)
    report_pub = node.create_publisher(CycleReport, f"{TOPIC_PREFIX}/cycle_report",
                                       interface.REPORT_QOS)
    deadline = time.monotonic() + MATCH_TIMEOUT
    while draw_pub.get_subscription_count() < 1 or report_pub.get_subscription_count() < 1:
        if time.monotonic() > deadline:
            print(json.dumps({"error": "no subscriber matched"}), flush=True)
            return 1
        time.sleep(0.01)
    time.sleep(SETTLE)
    draw = SupplyDraw(machine="bench", unit="unit", sample_period=2e-3,
                      cumulative_mass=[1e-3 * k for k in range(DRAW_SAMPLES)],
                      mass_flow=[1e-3] * DRAW_SAMPLES)
    report = CycleReport(machine="bench", unit="unit", accounting="supply_port",
                         air_mass=2.27e-3, energy=919.0)
    start = time.monotonic()
    sent_draw = sent_report = 0
    while sent_draw < count_draw or sent_report < count_report:
        now = time.monotonic() - start
        if sent_draw < count_draw and now >= sent_draw / DRAW_RATE:
            draw.cycle_index = sent_draw
            _stamp_now(draw.header)
            draw_pub.publish(draw)
            sent_draw += 1
        if sent_report < count_report and now >= sent_report / REPORT_RATE:
            report.cycle_index = sent_report
            _stamp_now(report.header)
            report_pub.publish(report)
            sent_report += 1
        due = [k / rate for k, n, rate in ((sent_draw, count_draw, DRAW_RATE),
                                           (sent_report, count_report, REPORT_RATE)) if k < n]
        if due:
            time.sleep(max(0.0, min(due) - (time.monotonic() - start)))
    draw_pub.wait_for_all_acked(rclpy.duration.Duration(seconds=5.0))
    report_pub.wait_for_all_acked(rclpy.duration.Duration(seconds=5.0))
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def _subscriber(count_draw, count_report, timeout):
    import rclpy

    from pneumo_msgs.msg import CycleReport, SupplyDraw
    from pneumo_twin.nodes import interface
    from pneumo_twin.nodes.runtime import make_executor

    rclpy.init()
    node = rclpy.create_node("bench_hosts_subscriber")
    latencies = {"supply_draw": [], "cycle_report": []}

    def on(kind):
        def callback(msg):
            sent = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            latencies[kind].append(time.time_ns() - sent)
        return callback

    node.create_subscription(SupplyDraw, f"{TOPIC_PREFIX}/supply_draw", on("supply_draw"),
                             interface.DRAW_QOS)
    node.create_subscription(CycleReport, f"{TOPIC_PREFIX}/cycle_report", on("cycle_report"),
                             interface.REPORT_QOS)
    executor = make_executor()
    executor.add_node(node)
    print(json.dumps({"ready": True}), flush=True)
    deadline = time.monotonic() + timeout
    while (len(latencies["supply_draw"]) < count_draw
           or len(latencies["cycle_report"]) < count_report) and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    print(json.dumps({"latency_ns": latencies}), flush=True)
    executor.shutdown(timeout_sec=1.0)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def _percentiles(values_ns):
    import numpy as np

    if not values_ns:
        return {"p50_ms": None, "p99_ms": None, "max_ms": None}
    values = np.asarray(values_ns, dtype=float) * 1e-6
    return {"p50_ms": float(np.percentile(values, 50)), "p99_ms": float(np.percentile(values, 99)),
            "max_ms": float(values.max())}


def trial(network, placement, env_extra, duration=DURATION):
    """One placement: subscriber in host ``sub``, publisher in ``pub`` (``across``) or in
    ``sub`` too (``same``).

    Returns
    -------
    dict
        Per message (``supply_draw``, ``cycle_report``): ``sent``, ``received``, ``p50_ms``,
        ``p99_ms``, ``max_ms``.
    """
    count_draw, count_report = int(DRAW_RATE * duration), int(REPORT_RATE * duration)
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET", PYTHONUNBUFFERED="1",
               **env_extra)
    for name in ("FASTDDS_BUILTIN_TRANSPORTS", "FASTRTPS_DEFAULT_PROFILES_FILE",
                 "ROS_STATIC_PEERS"):
        if name not in env_extra:
            env.pop(name, None)
    role = [sys.executable, "-m", "pneumo_twin.bench.hosts_bench", "--role"]
    timeout = MATCH_TIMEOUT + SETTLE + duration + 10.0
    sub = subprocess.Popen(network.command("sub", *role, "sub", "--count-draw", count_draw,
                                           "--count-report", count_report, "--timeout",
                                           timeout), env=env, stdout=subprocess.PIPE, text=True)
    pub_host = "pub" if placement == "across" else "sub"
    try:
        pub = subprocess.run(network.command(pub_host, *role, "pub", "--count-draw", count_draw,
                                             "--count-report", count_report),
                             env=env, capture_output=True, text=True, timeout=timeout + 10)
        out, _ = sub.communicate(timeout=timeout + 10)
    finally:
        if sub.poll() is None:
            sub.kill()
            sub.wait()
    if pub.returncode != 0:
        raise RuntimeError(f"publisher failed: {(pub.stdout + pub.stderr).strip()[-300:]}")
    lines = [json.loads(line) for line in out.splitlines() if line.startswith("{")]
    latencies = next(item["latency_ns"] for item in lines if "latency_ns" in item)
    sent = {"supply_draw": count_draw, "cycle_report": count_report}
    return {kind: {"sent": sent[kind], "received": len(values), **_percentiles(values)}
            for kind, values in latencies.items()}


def run(format="table", duration=DURATION):
    """Measure every placement and print the table (or one JSON object); return the figures."""
    from pneumo_twin.bench.netns import HostNetwork, remove_leftovers, unavailable_reason
    from pneumo_twin.commands.common import fail

    reason = unavailable_reason()
    if reason is not None:
        fail(f"bench hosts: no network namespaces here: {reason}")
    remove_leftovers()
    results = {}
    with HostNetwork(["pub", "sub"], tag="bench") as network:
        for label, placement, env_extra in PLACEMENTS:
            if format == "table":
                print(f"measuring: {label} ...", file=sys.stderr, flush=True)
            results[label] = trial(network, placement, env_extra, duration)
    if format == "json":
        print(json.dumps({"draw_rate_hz": DRAW_RATE, "report_rate_hz": REPORT_RATE,
                          "duration_s": duration, "placements": results}, indent=1))
        return results
    print(f"publish-to-receive latency, SupplyDraw at {DRAW_RATE:g} Hz and CycleReport at "
          f"{REPORT_RATE:g} Hz for {duration:g} s, twin QoS, rclpy subscriber")
    print(f"{'placement':<28} {'message':<13} {'received':>12} {'p50 ms':>8} {'p99 ms':>8} "
          f"{'max ms':>8}")
    for label, kinds in results.items():
        for kind, r in kinds.items():
            figures = "".join(f" {r[k]:>8.3f}" if r[k] is not None else f" {'-':>8}"
                              for k in ("p50_ms", "p99_ms", "max_ms"))
            print(f"{label:<28} {kind:<13} {r['received']:>5} of {r['sent']:<5}{figures}")
    return results


def main(argv=None):
    """The roles of one trial (inside a namespace); without ``--role``: :func:`run`."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--role", choices=("pub", "sub"))
    parser.add_argument("--count-draw", type=int, default=int(DRAW_RATE * DURATION))
    parser.add_argument("--count-report", type=int, default=int(REPORT_RATE * DURATION))
    parser.add_argument("--timeout", type=float, default=60.0)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    if args.role == "pub":
        return _publisher(args.count_draw, args.count_report)
    if args.role == "sub":
        return _subscriber(args.count_draw, args.count_report, args.timeout)
    run(format="json" if args.json else "table")
    return 0


if __name__ == "__main__":
    sys.exit(main())
