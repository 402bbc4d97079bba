"""Faults in the composed layout: a killed machine process is reported (ERROR, naming its
units) within the liveliness lease plus 1 s, its mass kept, the other machine served; a
cleanly stopped one is told from a lost one; an injected delay makes the machine report its
lag (WARN); an out-of-range or read-only run-time parameter is refused with a reason.

A plant of two machines (machine_1 of the default plant, and machine_2 with its units a and
b), both on the ideal supply, to keep the CPU low.
"""
from __future__ import annotations

import signal
import time

import pytest
import yaml

from twinlib import diag_values, spin_until, start_plant, wait_ready

pytestmark = [pytest.mark.ros, pytest.mark.timeout(180)]

COMPRESSOR = "pneumo_twin/plant/compressor"


@pytest.fixture(scope="module")
def two_machines(tmp_path_factory):
    from pneumo_twin.config import default_config_path

    source = default_config_path()
    document = yaml.safe_load(source.read_text())
    first = document["plant"]["machines"][0]
    second = dict(first, name="machine_2", units=first["units"][:2])
    document["plant"]["machines"] = [first, second]
    spec = document["plant"]["compressor"]["specific_power"]
    spec["record"] = str((source.parent / spec["record"]).resolve())
    path = tmp_path_factory.mktemp("two_machines") / "two_machines.yaml"
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    return path


def _start(tmp_path, config):
    plant, runner = start_plant(tmp_path, layout="composed", config=config,
                                supply_model="ideal")
    wait_ready(runner)
    return plant, runner


def _machine_2_process(runner):
    """machine_2's process, once the compressor counts both of its units' draws."""
    monitor = runner.monitor
    spin_until(runner, lambda: all(float(diag_values(monitor, COMPRESSOR).get(
        f"machine_2/{u}.cumulative_mass", 0.0)) > 0.0 for u in ("unit_a", "unit_b")), 30.0,
        "the compressor to count machine_2's draws")
    spec, process = next((spec, child) for spec, child in runner.children
                         if spec.machine == "machine_2")
    runner.expected_exits = {spec.name}
    return process


def _events(monitor, status, level, text, since):
    return [stamp for stamp, name, lvl, message in monitor.events
            if name == status and lvl == level and text in message and stamp >= since]


def test_killed_machine_is_reported_and_the_other_served(tmp_path, two_machines):
    from pneumo_twin.nodes.interface import LIVELINESS_LEASE_S

    plant, runner = _start(tmp_path, two_machines)
    try:
        monitor = runner.monitor
        victim = _machine_2_process(runner)
        killed = time.monotonic()
        victim.kill()
        spin_until(runner, lambda: all(_events(monitor, COMPRESSOR, 2, f"machine_2/{u}", killed)
                                       for u in ("unit_a", "unit_b")),
                   LIVELINESS_LEASE_S + 5.0, "ERROR statuses naming machine_2's units")
        delay = max(min(_events(monitor, COMPRESSOR, 2, f"machine_2/{u}", killed))
                    for u in ("unit_a", "unit_b")) - killed
        print(f"dead machine detected after {delay:.2f} s")
        assert delay <= LIVELINESS_LEASE_S + 1.0
        before = diag_values(monitor, COMPRESSOR)
        runner.spin_for(1.5)
        after = diag_values(monitor, COMPRESSOR)
        for unit in ("unit_a", "unit_b"):
            kept = float(after[f"machine_2/{unit}.cumulative_mass"])
            assert kept > 0.0 and kept == float(before[f"machine_2/{unit}.cumulative_mass"])
            assert after[f"machine_2/{unit}.alive"] == "False"
        for unit in ("unit_a", "unit_b", "unit_c"):      # machine_1 still served
            assert int(after[f"machine_1/{unit}.messages"]) \
                > int(before[f"machine_1/{unit}.messages"]) + 5
    finally:
        runner.stop()


def test_stopped_machine_is_told_from_a_lost_one(tmp_path, two_machines):
    from pneumo_twin.nodes.interface import LIVELINESS_LEASE_S

    plant, runner = _start(tmp_path, two_machines)
    try:
        monitor = runner.monitor
        victim = _machine_2_process(runner)
        stopped = time.monotonic()
        victim.send_signal(signal.SIGINT)
        assert victim.wait(timeout=15) == 0
        ended = "machine_2/unit_a,machine_2/unit_b"
        spin_until(runner, lambda: diag_values(monitor, COMPRESSOR).get("ended_units") == ended,
                   LIVELINESS_LEASE_S + 5.0, "the compressor to see machine_2 stopped")
        runner.spin_for(LIVELINESS_LEASE_S + 0.5)     # past the lease: still not lost
        compressor = diag_values(monitor, COMPRESSOR)
        assert compressor["lost_units"] == ""
        assert not _events(monitor, COMPRESSOR, 2, "machine_2", stopped)
    finally:
        runner.stop()


def _set_parameter(runner, node_name, name, value):
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    client = AsyncParameterClient(runner.monitor.node, node_name)
    assert client.wait_for_services(timeout_sec=10.0), f"no parameter services of {node_name}"
    future = client.set_parameters([Parameter(name, value=value)])
    spin_until(runner, future.done, 10.0, f"setting {node_name}.{name}")
    return future.result().results[0]


def test_injected_delay_is_reported_and_bad_parameters_refused(tmp_path):
    plant, runner = start_plant(tmp_path, layout="composed", supply_model="ideal")
    try:
        wait_ready(runner)
        node = "machine_1_distribution"
        refused = _set_parameter(runner, node, "lag_limit", 5.0)
        assert not refused.successful and "lag_limit" in refused.reason, refused.reason
        refused = _set_parameter(runner, node, "rate", 50.0)
        assert not refused.successful and "read-only" in refused.reason.lower(), refused.reason
        since = time.monotonic()
        assert _set_parameter(runner, node, "inject_delay", 0.02).successful
        status = "pneumo_twin/machine_1/distribution"
        spin_until(runner, lambda: _events(runner.monitor, status, 1, "behind real time", since),
                   5.0, "a WARN status of machine_1 about its lag")
        assert _set_parameter(runner, node, "inject_delay", 0.0).successful
        unit_status = "pneumo_twin/machine_1/unit_c/actuator"
        spin_until(runner, lambda: int(diag_values(runner.monitor, unit_status).get(
            "overruns", 0)) > 0, 5.0, "unit_c's status to count the overruns")
    finally:
        runner.stop()
