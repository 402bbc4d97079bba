"""A node in another ROS_DOMAIN_ID receives nothing from the twin; waiting for an endpoint
that never matches fails the test within the discovery timeout (10 s), never hangs."""
from __future__ import annotations

import os
import subprocess
import time

import pytest

from twinlib import DISCOVERY_TIMEOUT, wait_for_match

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(90)]


def _actuator(env, machine_note):
    from ament_index_python.packages import get_package_prefix

    exe = os.path.join(get_package_prefix("pneumo_twin"), "lib", "pneumo_twin", "actuator_node")
    return subprocess.Popen([exe, "--ros-args", "-r", f"__node:=isolation_{machine_note}",
                             "-p", "unit:=unit_a", "-p", "state_rate:=50.0"],
                            env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def _stop(process):
    if process.poll() is None:
        process.send_signal(2)
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


def test_other_domain_receives_nothing(ros_node, ros_spin, ros_env, other_ros_domain_id):
    from pneumo_msgs.msg import ActuatorState
    from pneumo_twin.nodes import interface

    received = []
    sub = ros_node.create_subscription(ActuatorState,
                                       interface.state_topic("machine_1", "unit_a"),
                                       received.append, interface.STATE_QOS)
    other_env = dict(ros_env, ROS_DOMAIN_ID=str(other_ros_domain_id))
    foreign = _actuator(other_env, "foreign")
    local = None
    try:
        assert foreign.stdout.readline().strip() == "READY", foreign.stderr.read()
        end = time.monotonic() + 2.5
        while time.monotonic() < end:
            ros_spin()
        assert foreign.poll() is None
        assert sub.get_publisher_count() == 0 and received == []
        # control: the same node in this session's domain is seen
        local = _actuator(ros_env, "local")
        assert local.stdout.readline().strip() == "READY", local.stderr.read()
        wait_for_match(lambda: sub.get_publisher_count() == 1 and received, ros_spin,
                       what="state from the actuator in this domain")
        assert all(msg.unit == "unit_a" for msg in received)
    finally:
        _stop(foreign)
        if local is not None:
            _stop(local)


def test_an_endpoint_that_never_matches_fails_in_time(ros_node, ros_spin):
    from pneumo_msgs.msg import SupplyDraw
    from pneumo_twin.nodes import interface

    assert DISCOVERY_TIMEOUT <= 10.0
    sub = ros_node.create_subscription(SupplyDraw, f"/pt_test_{os.getpid()}_nobody/draw",
                                       lambda msg: None, interface.DRAW_QOS)
    start = time.monotonic()
    with pytest.raises(pytest.fail.Exception, match="within 2 s"):
        wait_for_match(lambda: sub.get_publisher_count() > 0, ros_spin, timeout=2.0,
                       what="publisher")
    assert time.monotonic() - start < 3.0
