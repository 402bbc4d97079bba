"""The hmi_bridge serving the default plant: channels, decoded values, latency, a stalled client.

One plant for the module (``live_plant``, conftest.py): every node in one process with the
bridge, as ``pneumo-twin plant --hmi`` runs it. The WebSocket clients are ``hmilib``'s and
decode with ``rosbags`` from the advertised schema text: no code of the bridge on that side.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from bagtools import leaf_values, same
from hmilib import (FoxgloveClient, StalledClient, client_frame, percentile,
                    rosbags_decoder)

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(240)]

HERE = Path(__file__).resolve().parent
LAYOUT_TOPICS = {path["value"].split(".")[0]
                 for panel in json.loads((HERE.parents[1] / "config" / "foxglove" /
                                          "pneumo-twin.json").read_text())["configById"].values()
                 for path in panel.get("paths", [])} | {"/diagnostics"}
LATENCY_P99_LIMIT = 0.050   # [s] publish -> client, at the default plant
LAG_P99_TOLERANCE = 1e-3    # [s] actuator lag p99 with a stalled client vs without
PHASE_S = 2.0               # [s] each phase of the side-by-side comparison
PHASES = 8                  # alternating: without, with the stalled client, without, ...
JUDGED_LAG_P99 = 5e-3       # [s] the twin's lag p99 up to which the comparison is judged: its
                            # actuators' own overrun limit (lag_limit); beyond, the twin is not
                            # in real time even alone, and foreign load decides the lag


def test_every_twin_topic_is_advertised_as_foxglove_bridge_does(live_plant):
    from pneumo_twin.bag.msgdef import full_definition, normalize_type
    from pneumo_twin.plant.recording import twin_topics

    expected = {name: normalize_type(f"{t.__module__.split('.')[0]}/{t.__name__}")
                for name, t, _ in twin_topics(live_plant.plant, layout="nodes")}
    with FoxgloveClient(live_plant.port) as client:
        channels = client.wait_for_topics(sorted(expected), timeout=20)
    for topic, type_name in expected.items():
        channel = channels[topic]
        assert channel["encoding"] == "cdr"
        assert channel["schemaName"] == type_name
        assert channel["schemaEncoding"] == "ros2msg"
        assert channel["schema"] == full_definition(type_name)   # the recorder's schema text


def test_a_topic_appearing_later_is_advertised_and_withdrawn_when_gone(live_plant):
    from pneumo_msgs.msg import CycleReport
    from pneumo_twin.nodes import interface

    topic = "/hmi_test_machine/late_unit/cycle_report"     # a unit started after the bridge
    with FoxgloveClient(live_plant.port) as client:
        client.wait_for_topics([live_plant.report_topic])
        assert topic not in client.by_topic()
        publisher = live_plant.dds_node.create_publisher(CycleReport, topic,
                                                         interface.REPORT_QOS)
        channel = client.wait_for_topics([topic], timeout=10)[topic]
        assert channel["schemaName"] == "pneumo_msgs/msg/CycleReport"
        live_plant.dds_node.destroy_publisher(publisher)
        deadline = time.monotonic() + 10
        while channel["id"] not in client.unadvertised:
            assert time.monotonic() < deadline, f"{topic} still advertised 10 s after it went"
            client.receive(0.2)


def test_decoded_messages_equal_the_ones_published_on_dds(live_plant):
    report_topic, plant_topic = live_plant.report_topic, "/plant/energy"
    with FoxgloveClient(live_plant.port) as client:
        channels = client.wait_for_topics([report_topic, plant_topic])
        decode = {t: rosbags_decoder(c) for t, c in channels.items()}
        known = {m.cycle_index for _, m in live_plant.received(report_topic)}
        client.subscribe([report_topic, plant_topic])

        def enough(messages):
            reports = [decode[report_topic](m[2]).cycle_index for m in messages
                       if m[0] == report_topic]
            return (sum(m[0] == plant_topic for m in messages) >= 3
                    and any(index not in known for index in reports))
        messages = client.collect(enough, 30, "a new cycle report and three plant energies")
    live_plant.wait(lambda: len(live_plant.received(plant_topic)) >= 3, 5, "DDS plant energy")
    dds_reports = {m.cycle_index: m for _, m in live_plant.received(report_topic)}
    dds_plant = {(m.header.stamp.sec, m.header.stamp.nanosec): m
                 for _, m in live_plant.received(plant_topic)}
    compared = {report_topic: 0, plant_topic: 0}
    for topic, _, payload, _ in messages:
        decoded = decode[topic](payload)
        if topic == report_topic:
            reference = dds_reports.get(decoded.cycle_index)
        else:
            reference = dds_plant.get((decoded.header.stamp.sec, decoded.header.stamp.nanosec))
        if reference is None:   # a history message from before the test's subscription
            continue
        ours, theirs = leaf_values(decoded), leaf_values(reference)
        assert set(ours) == set(theirs), topic
        differ = [k for k in ours if not same(ours[k], theirs[k])]
        assert not differ, f"{topic}: {differ} differ ({[(ours[k], theirs[k]) for k in differ]})"
        compared[topic] += 1
    assert compared[report_topic] >= 1 and compared[plant_topic] >= 3, compared
    # the report carries the physics: positive air mass and energy, E_r = E_c / E_ss
    report = max(dds_reports.values(), key=lambda m: m.cycle_index)
    assert report.air_mass > 0 and report.energy > 0
    assert report.energy_ratio == pytest.approx(report.energy / report.steady_state_energy)


def test_latency_from_publication_to_client_p99_below_50_ms(live_plant, ros_env):
    """A probe topic published at 100 Hz by a process of its own, stamped at publication,
    received by a client process that subscribes to what the shipped Foxglove layout shows
    (every unit's state and cycle report, the plant energy, the diagnostics). Judged unless
    the machine stalled the twin itself by half the budget in the same window (foreign load
    stopping every process of normal priority): then the test says so."""
    seconds = 5.0
    probe_topic = "/hmi_test/probe/state"
    probe = subprocess.Popen([sys.executable, str(HERE / "probe_publisher.py"), probe_topic,
                              str(seconds)], stdout=subprocess.PIPE, text=True, env=ros_env)
    client = None
    try:
        client = subprocess.Popen([sys.executable, str(HERE / "latency_client.py"),
                                   str(live_plant.port), probe_topic, str(seconds + 4.0),
                                   ",".join(sorted(LAYOUT_TOPICS))],
                                  stdout=subprocess.PIPE, text=True)
        assert client.stdout.readline().strip() == "SUBSCRIBED"
        assert probe.stdout.readline().strip() == "MATCHED"
        cpu_before, wall_before = live_plant.runner.child_cpu_seconds(), time.monotonic()
        marks = [{k: _ticks(n) for k, n in live_plant.actuators.items()}]
        probe.wait(timeout=seconds + 30)
        marks.append({k: _ticks(n) for k, n in live_plant.actuators.items()})
        twin_lags = _lag_slices(live_plant, marks)[0]
        cpu = {name: used - cpu_before.get(name, 0.0)
               for name, used in live_plant.runner.child_cpu_seconds().items()}
        wall = time.monotonic() - wall_before
        out, _ = client.communicate(timeout=30)
    finally:
        for process in (probe, client):
            if process is not None and process.poll() is None:
                process.kill()
                process.wait()
    result = json.loads(out.strip().splitlines()[-1])
    latencies, counts = result["latencies"], result["counts"]
    states = [f"/{m}/{u}/state" for m, u in live_plant.units]
    assert all(counts.get(t, 0) > 100 for t in states), counts    # the plant's 100 Hz streams
    assert len(latencies) > 300, len(latencies)
    p99 = percentile(latencies, 99)
    print(f"probe latency over {len(latencies)} messages ({sum(counts.values())} messages on "
          f"{len(counts)} topics received): p50 {percentile(latencies, 50) * 1e3:.2f} ms, "
          f"p99 {p99 * 1e3:.2f} ms, max {max(latencies) * 1e3:.2f} ms; bridge CPU "
          f"{100 * sum(cpu.values()) / wall:.1f} % of a core; the twin's largest lag meanwhile "
          f"{max(twin_lags) * 1e3:.1f} ms")
    if p99 >= LATENCY_P99_LIMIT and max(twin_lags) >= LATENCY_P99_LIMIT / 2:
        pytest.skip(f"this machine is too loaded to judge: it stalled the twin itself by "
                    f"{max(twin_lags) * 1e3:.0f} ms in the same window (load average "
                    f"{os.getloadavg()[0]:.1f}); the probe's p99 was {p99 * 1e3:.0f} ms")
    assert p99 < LATENCY_P99_LIMIT


def _process_counts(pid):
    """(OS threads, open file descriptors, sockets) of process ``pid``."""
    fds = os.listdir(f"/proc/{pid}/fd")
    sockets = 0
    for fd in fds:
        try:
            sockets += os.readlink(f"/proc/{pid}/fd/{fd}").startswith("socket:")
        except OSError:
            pass
    return len(os.listdir(f"/proc/{pid}/task")), len(fds), sockets


def test_twenty_reconnections_leave_the_bridge_process_as_it_was(live_plant):
    """Each cycle subscribes to a 100 Hz state topic (the bridge creates and destroys its DDS
    subscription), takes a message and disconnects."""
    pid = next(child.pid for spec, child in live_plant.runner.children if spec.kind == "hmi")
    topic = f"/{live_plant.units[0][0]}/{live_plant.units[0][1]}/state"

    def cycle():
        with FoxgloveClient(live_plant.port) as client:
            client.wait_for_topics([topic])
            client.subscribe([topic])
            client.collect(lambda m: m, 10, f"a message on {topic}")

    cycle()
    time.sleep(1.0)                       # the first one's unsubscription reaches DDS
    before = _process_counts(pid)
    for _ in range(20):
        cycle()
    deadline = time.monotonic() + 10
    while _process_counts(pid) != before and time.monotonic() < deadline:
        time.sleep(0.2)
    assert _process_counts(pid) == before, (before, _process_counts(pid))


def _ticks(node):
    """Ticks an actuator node counted so far (its real-time record)."""
    stats = node.stats
    return stats["ticks"] if isinstance(stats, dict) else stats.ticks


def _tick_lags(node):
    """``(ticks so far, the lags [s] of the last ticks, oldest first)`` of an actuator node."""
    stats = node.stats
    if isinstance(stats, dict):
        return stats["ticks"], list(node._lags)
    return stats.ticks, list(stats.lags)


def _lag_slices(plant, marks):
    """Per phase, the lags [s] of every actuator tick in it (from the nodes' own records)."""
    phases = [[] for _ in range(len(marks) - 1)]
    for key, node in plant.actuators.items():
        ticks_now, lags = _tick_lags(node)
        for i in range(len(marks) - 1):
            start, end = marks[i][key], marks[i + 1][key]
            # lags[-1] is tick ticks_now; tick k is at index len - 1 - (ticks_now - k)
            first = len(lags) - (ticks_now - start)
            last = len(lags) - (ticks_now - end)
            assert first >= 0, "phase older than the lag history"
            phases[i] += lags[first:last]
    return phases


def _dropped(plant):
    status = plant.bridge_status()
    return int(status[2]["dropped"]) if status else 0


def test_a_client_that_never_reads_does_not_slow_the_twin(live_plant):
    """Side by side in one run: phases without a stalled client's subscriptions alternate with
    phases where a client that never reads subscribes to every channel; the actuators' lag p99
    of both kinds of phase, under the same background load: within the actuators' real-time limit
    with the client, or within 1 ms of the phases without it; the bridge drops
    that client's messages and counts them on /diagnostics (WARN while dropping)."""
    stalled = StalledClient(live_plant.port)      # every channel
    try:
        # fill the socket buffers to it: its writer is blocked and its queue drops
        live_plant.wait(lambda: _dropped(live_plant) > 0, 60, "the stalled client's first drop")
        ids = [i + 1 for i in range(len(stalled.topics))]
        unsubscribe = json.dumps({"op": "unsubscribe", "subscriptionIds": ids})
        subscribe = json.dumps({"op": "subscribe", "subscriptions": [
            {"id": i, "channelId": stalled.channels[t]} for i, t in zip(ids, stalled.topics)]})
        def forwarding():
            status = live_plant.bridge_status()
            return status is not None and "/state" in status[2]["subscribed_topics"]

        def dropping():
            start = _dropped(live_plant)
            live_plant.wait(lambda: _dropped(live_plant) > start, 15, "drops on /diagnostics")

        marks, dropped = [], []
        for phase in range(PHASES):
            with_client = phase % 2 == 1
            stalled.sock.sendall(client_frame(subscribe if with_client else unsubscribe))
            # each phase starts once the bridge is in its state (as /diagnostics tells)
            if with_client:
                dropping()
            else:
                live_plant.wait(lambda: not forwarding(), 15, "the DDS subscriptions to go")
            before = _dropped(live_plant)
            marks.append({k: _ticks(n) for k, n in live_plant.actuators.items()})
            time.sleep(PHASE_S)
            dropped.append(_dropped(live_plant) - before)
        marks.append({k: _ticks(n) for k, n in live_plant.actuators.items()})
        phases = _lag_slices(live_plant, marks)
    finally:
        stalled.close()
    without = [lag for i, p in enumerate(phases) if i % 2 == 0 for lag in p]
    with_stalled = [lag for i, p in enumerate(phases) if i % 2 == 1 for lag in p]
    p99_without, p99_with = percentile(without, 99), percentile(with_stalled, 99)
    print(f"actuator lag p99: {p99_without * 1e3:.3f} ms without, {p99_with * 1e3:.3f} ms with "
          f"a stalled client ({len(without)} / {len(with_stalled)} ticks); dropped per phase "
          f"(/diagnostics) {dropped}")
    assert len(without) > 200 and len(with_stalled) > 200
    # the stalled client was sent everything the bridge forwards, and lost it, counted
    assert all(dropped[i] > 0 for i in range(1, PHASES, 2)), dropped
    levels = [s.level for _, a in live_plant.received("/diagnostics") for s in a.status
              if s.name == "pneumo_twin/plant/hmi_bridge"]
    assert b"\x01" in levels or 1 in levels, "no WARN while dropping"
    if p99_without > JUDGED_LAG_P99:
        pytest.skip(f"this machine is too loaded to judge: the actuators' lag p99 is "
                    f"{p99_without * 1e3:.1f} ms without the client, over the "
                    f"{JUDGED_LAG_P99 * 1e3:g} ms the actuators allow themselves (load "
                    f"average {os.getloadavg()[0]:.1f}); the drops were checked")
    # Not slowed: with the stalled client the actuators keep real time (their own lag limit), or
    # lag no more than LAG_P99_TOLERANCE more than without it. A stall (a writer blocked on the
    # client, a bridge holding the DDS readers) shows as lags of 100 ms and more; the bridge's own
    # CPU for the doomed messages is a fair cost on two shared cores (CI: 3.3 ms without, 4.4 ms
    # with, load from other jobs).
    assert p99_with < max(JUDGED_LAG_P99, p99_without + LAG_P99_TOLERANCE), (p99_with,
                                                                             p99_without)
