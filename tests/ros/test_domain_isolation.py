"""A node in another ROS_DOMAIN_ID receives nothing from this session's domain."""
from __future__ import annotations

import os
import time

import pytest

from rosproc import RosProcess

pytestmark = [pytest.mark.ros, pytest.mark.timeout(60)]

LISTEN_SECONDS = 2.5
TYPE = "std_msgs/msg/String"


def test_other_domain_receives_nothing(ros_node, ros_spin, ros_env, other_ros_domain_id) -> None:
    from std_msgs.msg import String

    from publish_all import QOS, topic_of

    prefix = f"/pt_test_{os.getpid()}_isolation"
    received: list = []
    sub = ros_node.create_subscription(String, topic_of(prefix, TYPE), received.append, QOS)

    ros_env["ROS_DOMAIN_ID"] = str(other_ros_domain_id)
    helper = RosProcess(
        "publish_all.py", ["--prefix", prefix, "--no-wait-match", "--period", "0.05", TYPE],
        ros_env,
    )
    try:
        helper.expect_line("PUBLISHED", timeout=20)
        end = time.monotonic() + LISTEN_SECONDS
        while time.monotonic() < end:
            ros_spin()
        assert helper.proc.poll() is None, f"helper died: {helper.describe()}"
        assert sub.get_publisher_count() == 0
        assert received == []
        assert helper.finish() == 0, helper.describe()
    finally:
        helper.kill()
