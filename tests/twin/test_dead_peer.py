"""Dead peer and overruns: SIGKILL one actuator process mid-run; the compressor and the
distribution report it on /diagnostics (ERROR, naming the unit) within the liveliness lease
plus 1 s, keep its mass so far and go on serving the others. An injected delay makes an
actuator report overruns (WARN); an out-of-range run-time parameter is refused with a reason.
"""
from __future__ import annotations

import time

import pytest

from twinlib import actuator_status, diag_values, spin_until, start_plant

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(120)]

COMPRESSOR = "pneumo_twin/plant/compressor"
DISTRIBUTION = "pneumo_twin/machine_1/distribution"


def _set_parameter(runner, node_name, name, value):
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    client = AsyncParameterClient(runner.monitor.node, node_name)
    assert client.wait_for_services(timeout_sec=10.0), f"no parameter services of {node_name}"
    future = client.set_parameters([Parameter(name, value=value)])
    spin_until(runner, future.done, 10.0, f"setting {node_name}.{name}")
    return future.result().results[0]


def _error_event(monitor, status, unit, since):
    for stamp, name, level, message in monitor.events:
        if name == status and level == 2 and unit in message and stamp >= since:
            return stamp
    return None


def test_overrun_reported_and_bad_parameter_refused(tmp_path):
    plant, runner = start_plant(tmp_path)
    try:
        node = "machine_1_unit_c_actuator"
        refused = _set_parameter(runner, node, "lag_limit", 5.0)
        assert not refused.successful and "lag_limit" in refused.reason, refused.reason
        refused = _set_parameter(runner, node, "rate", 50.0)
        assert not refused.successful and "read-only" in refused.reason.lower(), refused.reason
        since = time.monotonic()
        assert _set_parameter(runner, node, "inject_delay", 0.02).successful
        status = actuator_status("machine_1", "unit_c")

        def warned():
            return any(name == status and level == 1 and "behind real time" in message
                       and stamp >= since for stamp, name, level, message
                       in runner.monitor.events)
        spin_until(runner, warned, 5.0, "a WARN status of unit_c about its lag")
        assert _set_parameter(runner, node, "inject_delay", 0.0).successful
        assert int(diag_values(runner.monitor, status)["overruns"]) > 0
    finally:
        runner.stop()


def _unit_a_process(runner):
    """unit_a's actuator process, once the compressor and the distribution have both received
    its draw (each matches the actuator on its own; the distribution can be seconds later on
    a busy machine, and a peer it never matched cannot be lost to it). Its exit is expected."""
    monitor = runner.monitor
    spin_until(runner, lambda: float(diag_values(monitor, COMPRESSOR).get(
        "machine_1/unit_a.cumulative_mass", 0.0)) > 0.0
        and int(diag_values(monitor, DISTRIBUTION).get("unit_a.messages", 0)) > 0, 20.0,
        "the compressor and the distribution to count unit_a's draw")
    spec, process = next((spec, child) for spec, child in runner.children
                         if spec.unit == "unit_a")
    runner.expected_exits = {spec.name}
    return process


def test_killed_actuator_is_reported_and_the_others_are_served(tmp_path):
    from pneumo_twin.nodes.interface import LIVELINESS_LEASE_S

    plant, runner = start_plant(tmp_path)
    try:
        monitor = runner.monitor
        victim = _unit_a_process(runner)
        killed = time.monotonic()
        victim.kill()
        spin_until(runner, lambda: _error_event(monitor, COMPRESSOR, "unit_a", killed)
                   and _error_event(monitor, DISTRIBUTION, "unit_a", killed),
                   LIVELINESS_LEASE_S + 5.0, "ERROR statuses naming unit_a")
        delays = {name: _error_event(monitor, name, "unit_a", killed) - killed
                  for name in (COMPRESSOR, DISTRIBUTION)}
        print("dead-peer detection after SIGKILL [s]:", delays)
        assert max(delays.values()) <= LIVELINESS_LEASE_S + 1.0, delays

        before = diag_values(monitor, COMPRESSOR)
        supply_before = len(monitor.supply["machine_1/unit_b"][0])
        runner.spin_for(1.5)
        after = diag_values(monitor, COMPRESSOR)
        kept = float(after["machine_1/unit_a.cumulative_mass"])
        assert kept > 0.0 and kept == float(before["machine_1/unit_a.cumulative_mass"])
        assert after["machine_1/unit_a.alive"] == "False"
        assert "machine_1/unit_a" in monitor.compressor["stale_units"]
        for unit in ("unit_b", "unit_c"):       # still counted
            assert int(after[f"machine_1/{unit}.messages"]) \
                > int(before[f"machine_1/{unit}.messages"]) + 20
        assert len(monitor.supply["machine_1/unit_b"][0]) > supply_before + 20
        distribution = diag_values(monitor, DISTRIBUTION)
        assert distribution["unit_a.alive"] == "False" and distribution["unit_b.alive"] == "True"
    finally:
        runner.stop()


def test_stopped_actuator_is_told_from_a_lost_one(tmp_path):
    """SIGINT (a clean stop) deletes the draw writer: not a lost peer, no ERROR, mass kept."""
    import signal

    from pneumo_twin.nodes.interface import LIVELINESS_LEASE_S

    plant, runner = start_plant(tmp_path)
    try:
        monitor = runner.monitor
        victim = _unit_a_process(runner)
        stopped = time.monotonic()
        victim.send_signal(signal.SIGINT)
        assert victim.wait(timeout=10) == 0
        spin_until(runner, lambda: diag_values(monitor, COMPRESSOR).get("ended_units")
                   == "machine_1/unit_a"
                   and diag_values(monitor, DISTRIBUTION).get("ended_units") == "unit_a",
                   LIVELINESS_LEASE_S + 5.0, "both consumers to see unit_a stopped")
        runner.spin_for(LIVELINESS_LEASE_S + 0.5)     # past the lease: still not lost
        compressor = diag_values(monitor, COMPRESSOR)
        assert compressor["lost_units"] == "" and compressor["machine_1/unit_a.alive"] == "False"
        assert float(compressor["machine_1/unit_a.cumulative_mass"]) > 0.0
        assert diag_values(monitor, DISTRIBUTION)["lost_units"] == ""
        for name in (COMPRESSOR, DISTRIBUTION):
            assert _error_event(monitor, name, "unit_a", stopped) is None, name
    finally:
        runner.stop()
