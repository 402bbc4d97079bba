"""The recorder node in its own OS process, fed by a publisher process on three topics.

After SIGTERM the bag holds exactly what was published; after SIGKILL, ``bag recover`` gets
back every message sent more than flush_period + margin before the kill.
"""
from __future__ import annotations

import os
import signal
import subprocess
import time

import pytest
from bagtools import (DISCOVERY_TIMEOUT, HERE, RosProcess, read_mcap, read_rosbags,
                      recorder_process, run_module, wait_until)

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(90)]

SUFFIXES = ("state", "command", "draw")
TYPES = {"state": "pneumo_msgs/msg/ActuatorState", "command": "pneumo_msgs/msg/ValveCommand",
         "draw": "pneumo_msgs/msg/SupplyDraw"}


def _stop(proc, sig=signal.SIGTERM, timeout=15.0):
    """Send ``sig`` and wait; returns (returncode, stderr)."""
    if proc.poll() is None:
        proc.send_signal(sig)
    try:
        _, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        pytest.fail(f"recorder did not exit within {timeout:g} s of {sig!r}", pytrace=False)
    return proc.returncode, err


def test_sigterm_closes_a_bag_with_exactly_the_published_counts(tmp_path, ros_env):
    prefix = f"/pt_bag_{os.getpid()}_term"
    bag = tmp_path / "recorded"
    recorder = recorder_process(bag, ros_env, "flush_period_s:=0.5")
    publisher = None
    try:
        publisher = RosProcess(str(HERE / "bag_publisher.py"),
                               ["--prefix", prefix, "--count", "700"], ros_env)
        publisher.expect_line("MATCHED", DISCOVERY_TIMEOUT + 5)
        publisher.expect_line("DONE", 30)
        code, err = _stop(recorder)
        assert code == 0, err
        assert "Traceback" not in err
    finally:
        if publisher is not None:
            publisher.kill()
        if recorder.poll() is None:
            recorder.kill()
            recorder.communicate()

    _, counts = read_rosbags(bag)
    assert {t: c for t, c in counts.items() if t.startswith(prefix)} == {
        f"{prefix}/{s}": (TYPES[s], 700) for s in SUFFIXES}
    rows = [r for r in read_mcap(bag) if r[0].startswith(prefix)]
    assert len(rows) == 3 * 700
    for suffix in SUFFIXES:
        mine = [r for r in rows if r[0] == f"{prefix}/{suffix}"]
        assert [r[4].cycle_index for r in mine] == list(range(700))  # in order, none lost
        assert all(a[2] <= b[2] for a, b in zip(mine, mine[1:]))  # log time monotonic
        # publish_time is the header stamp (the send time), log_time the receive time
        for _, _, log_time, publish_time, decoded in mine:
            stamp = decoded.header.stamp.sec * 10**9 + decoded.header.stamp.nanosec
            assert publish_time == stamp and 0 <= log_time - stamp < 5 * 10**9


def test_sigkill_then_recover_keeps_everything_before_the_last_flush(tmp_path, ros_env):
    flush_period = 0.5
    margin = 0.5
    prefix = f"/pt_bag_{os.getpid()}_kill"
    bag = tmp_path / "killed"
    recorder = recorder_process(bag, ros_env, f"flush_period_s:={flush_period}")
    publisher = None
    try:
        publisher = RosProcess(str(HERE / "bag_publisher.py"),
                               ["--prefix", prefix, "--round-rate", "200"], ros_env)
        publisher.expect_line("MATCHED", DISCOVERY_TIMEOUT + 5)
        matched = time.monotonic()
        wait_until(lambda: time.monotonic() - matched > 2.5, 10, "2.5 s of recording")
        kill_ns = time.time_ns()
        recorder.send_signal(signal.SIGKILL)
        recorder.communicate(timeout=10)
        sent = [tuple(map(int, line.split()[1:])) for line in list(publisher.stdout)
                if line.startswith("R ")]
    finally:
        if publisher is not None:
            publisher.kill()
        if recorder.poll() is None:
            recorder.kill()
            recorder.communicate()
    assert not (bag / "metadata.yaml").exists()
    old_enough = {k for k, stamp in sent if stamp < kill_ns - (flush_period + margin) * 1e9}
    assert len(old_enough) > 300, f"only {len(old_enough)} rounds older than the last flush"

    out = tmp_path / "killed_recovered"
    result = run_module("pneumo_twin.commands.bag", "recover", bag, "-o", out)
    assert "Traceback" not in result.stderr
    assert result.returncode == 0, result.stderr
    assert "not closed" in result.stderr
    rows = [r for r in read_mcap(out) if r[0].startswith(prefix)]
    for suffix in SUFFIXES:
        got = {r[4].cycle_index for r in rows if r[0] == f"{prefix}/{suffix}"}
        assert old_enough <= got, f"{suffix}: lost {sorted(old_enough - got)[:10]}..."
        assert f"{prefix}/{suffix}: {len(got)}" in result.stdout
    _, counts = read_rosbags(out)
    assert sum(c for t, (_, c) in counts.items() if t.startswith(prefix)) == len(rows)
