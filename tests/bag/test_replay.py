"""``pneumo-twin replay`` (as ``python -m pneumo_twin.commands.replay``) publishes a bag into a
subscriber of another process: same messages, same order, original timing scaled by --rate."""
from __future__ import annotations

import os
import subprocess
import sys
import time

import pytest
from bagtools import DISCOVERY_TIMEOUT, wait_until

pytestmark = [pytest.mark.ros, pytest.mark.timeout(60)]

GAPS_MS = [40, 80, 40, 120, 60, 40, 100, 40, 80, 40, 60, 40, 120, 40, 60]
TOLERANCE_S = 0.05  # any single message [s]: scheduling hiccups on a busy 2-core machine
TYPICAL_S = 0.005  # median gap error [s]


@pytest.fixture
def replay_bag(tmp_path):
    """ValveCommand messages alternating between two topics with irregular gaps."""
    from rclpy.serialization import serialize_message

    from pneumo_msgs.msg import ValveCommand
    from pneumo_twin.bag import write_bag

    t = 1_700_000_000 * 10**9
    messages = []
    for k in range(len(GAPS_MS) + 1):
        msg = ValveCommand(unit="unit_a" if k % 2 == 0 else "unit_b", command=k % 2,
                           cycle_index=k)
        messages.append(("/a/valve_command" if k % 2 == 0 else "/b/valve_command",
                         serialize_message(msg), t))
        if k < len(GAPS_MS):
            t += GAPS_MS[k] * 10**6
    path = tmp_path / "replay"
    write_bag(path, [("/a/valve_command", "pneumo_msgs/msg/ValveCommand"),
                     ("/b/valve_command", "pneumo_msgs/msg/ValveCommand")], messages)
    return path


@pytest.mark.parametrize("rate", [1.0, 2.0])
def test_replay_keeps_order_and_timing(replay_bag, rate, ros_node, ros_spin, ros_env):
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from pneumo_msgs.msg import ValveCommand

    prefix = f"/pt_replay_{os.getpid()}_{int(rate)}"
    received = []
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    subscriptions = []
    for name in ("a", "b"):
        subscriptions.append(ros_node.create_subscription(
            ValveCommand, f"{prefix}/{name}",
            lambda msg, info, name=name: received.append(
                (info["source_timestamp"] / 1e9, name, msg.cycle_index, msg.unit, msg.command,
                 time.monotonic())), qos))
    cmd = [sys.executable, "-m", "pneumo_twin.commands.replay", str(replay_bag),
           "--rate", str(rate), "--wait-for-subscribers", "1", "--timeout",
           str(DISCOVERY_TIMEOUT), "--remap", f"/a/valve_command:={prefix}/a",
           "--remap", f"/b/valve_command:={prefix}/b", "--start-paused"]
    replay = subprocess.Popen(cmd, env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True, stdin=subprocess.PIPE)
    try:
        # Both sides matched (replay waits for its subscribers, we for its publishers), then go.
        wait_until(lambda: all(s.get_publisher_count() >= 1 for s in subscriptions)
                   or replay.poll() is not None, DISCOVERY_TIMEOUT,
                   "the replay's publishers", spin=ros_spin)
        assert replay.stdout.readline().strip() == "PAUSED", replay.stderr.read()
        replay.stdin.write("\n")
        replay.stdin.flush()
        expected = len(GAPS_MS) + 1
        wait_until(lambda: len(received) >= expected or replay.poll() not in (None, 0),
                   DISCOVERY_TIMEOUT + 10, lambda: f"{expected} messages, got {len(received)}",
                   spin=ros_spin)
        out, err = replay.communicate(timeout=15)
    finally:
        if replay.poll() is None:
            replay.kill()
            replay.communicate()
    assert replay.returncode == 0, err
    assert "Traceback" not in err
    assert f"replayed {expected} message(s) on 2 topic(s)" in out
    assert [r[2] for r in received] == list(range(expected))
    assert [r[1] for r in received] == ["a" if k % 2 == 0 else "b" for k in range(expected)]
    assert [(r[3], r[4]) for r in received] == [
        ("unit_a" if k % 2 == 0 else "unit_b", k % 2) for k in range(expected)]
    # Timing of what the replay controls: each message's DDS source timestamp (taken by the
    # replay's writer when it published) within TOLERANCE_S of its schedule (the original offsets
    # / rate, from the first message), and the typical gap error within a few ms. Arrival times
    # add this process's own scheduling and a reliable repair after a lost first sample (seen on
    # a loaded CI machine: the first 11 messages arrived together 0.32 s late); they are not the
    # replay's timing.
    gaps = [b[0] - a[0] for a, b in zip(received, received[1:])]
    want = [g / 1000 / rate for g in GAPS_MS]
    schedule = [sum(want[:k]) for k in range(expected)]
    late = [(k, round(r[0] - received[0][0] - s, 4)) for k, (r, s) in
            enumerate(zip(received, schedule)) if abs(r[0] - received[0][0] - s) > TOLERANCE_S]
    assert not late, f"arrivals off their schedule by more than {TOLERANCE_S} s: {late}"
    errors = sorted(abs(g - w) for g, w in zip(gaps, want))
    assert errors[len(errors) // 2] < TYPICAL_S, f"median inter-arrival error {errors}"


def test_replay_without_subscribers_fails_in_one_line(replay_bag, ros_env):
    result = subprocess.run(
        [sys.executable, "-m", "pneumo_twin.commands.replay", str(replay_bag), "--remap",
         f"/a/valve_command:=/pt_replay_{os.getpid()}_none", "--topics", "/a/valve_command",
         "--wait-for-subscribers", "1", "--timeout", "0.5"],
        env=ros_env, capture_output=True, text=True, timeout=30, stdin=subprocess.DEVNULL)
    assert result.returncode == 1
    assert "Traceback" not in result.stderr
    assert result.stderr.strip().startswith("pneumo-twin: error: subscribers did not match")


def test_replay_start_offset_and_topic_selection(replay_bag, ros_node, ros_spin, ros_env):
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from pneumo_msgs.msg import ValveCommand

    topic = f"/pt_replay_{os.getpid()}_offset"
    received = []
    subscription = ros_node.create_subscription(
        ValveCommand, topic, lambda msg: received.append(msg.cycle_index),
        QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    replay = subprocess.Popen(
        [sys.executable, "-m", "pneumo_twin.commands.replay", str(replay_bag), "--rate", "4",
         "--start-offset", "0.5", "--topics", "/a/valve_command", "--remap",
         f"/a/valve_command:={topic}", "--wait-for-subscribers", "1", "--start-paused"],
        env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        stdin=subprocess.PIPE)
    offsets = [sum(GAPS_MS[:k]) for k in range(len(GAPS_MS) + 1)]
    expected = [k for k, t in enumerate(offsets) if k % 2 == 0 and t >= 500]
    try:
        wait_until(lambda: subscription.get_publisher_count() >= 1 or replay.poll() is not None,
                   DISCOVERY_TIMEOUT, "the replay's publisher", spin=ros_spin)
        assert replay.stdout.readline().strip() == "PAUSED", replay.stderr.read()
        replay.stdin.write("\n")
        replay.stdin.flush()
        wait_until(lambda: len(received) >= len(expected) or replay.poll() not in (None, 0),
                   DISCOVERY_TIMEOUT, lambda: f"{expected}, got {received}", spin=ros_spin)
        out, err = replay.communicate(timeout=15)
    finally:
        if replay.poll() is None:
            replay.kill()
            replay.communicate()
    assert replay.returncode == 0, err
    assert received == expected
    assert f"replayed {len(expected)} message(s) on 1 topic(s)" in out
