"""With ``use_sim_time`` the actuator's model time follows ``/clock``, not the wall clock."""
from __future__ import annotations

import os
import subprocess
import time

import pytest

from twinlib import wait_for_match

pytestmark = [pytest.mark.ros, pytest.mark.timeout(60)]

T0 = 1000.0   # [s] sim time of the first /clock message


def test_actuator_follows_the_simulated_clock(ros_node, ros_spin, ros_env):
    from ament_index_python.packages import get_package_prefix
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    from pneumo_msgs.msg import ActuatorState
    from pneumo_twin.nodes import interface

    clock_pub = ros_node.create_publisher(Clock, "/clock", QoSProfile(
        depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
    states = []
    ros_node.create_subscription(ActuatorState, interface.state_topic("machine_1", "unit_a"),
                                 states.append, interface.STATE_QOS)
    exe = os.path.join(get_package_prefix("pneumo_twin"), "lib", "pneumo_twin", "actuator_node")
    process = subprocess.Popen([exe, "--ros-args", "-r", "__node:=sim_time_actuator",
                                "-p", "unit:=unit_a", "-p", "use_sim_time:=true"],
                               env=ros_env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    try:
        assert process.stdout.readline().strip() == "READY", process.stderr.read()
        sim = T0

        def tick():
            nonlocal sim
            sim += 0.005                      # half speed: 5 ms of sim time per 10 ms
            msg = Clock()
            msg.clock.sec, msg.clock.nanosec = int(sim), int(round((sim % 1) * 1e9))
            clock_pub.publish(msg)
            ros_spin()
            time.sleep(0.005)

        wait_for_match(lambda: clock_pub.get_subscription_count() > 0 and states, tick,
                       what="state under the simulated clock")
        wall_start, sim_start = time.monotonic(), sim
        while time.monotonic() - wall_start < 2.0:
            tick()
        stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in states]
        assert all(T0 <= s <= sim + 1e-6 for s in stamps), (min(stamps), max(stamps), sim)
        assert stamps[-1] > sim_start                 # it kept following /clock
        assert sim - stamps[-1] < 0.1
    finally:
        process.send_signal(2)
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
