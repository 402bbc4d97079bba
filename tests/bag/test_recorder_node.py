"""The Recorder node in-process (private context, spin_once): what it selects, the QoS it
records, and its parameter checks."""
from __future__ import annotations

import os

import pytest
from bagtools import read_rosbags, wait_until

pytestmark = [pytest.mark.ros, pytest.mark.timeout(60)]


def _recorder(ros_executor, **params):
    from rclpy.parameter import Parameter

    from pneumo_twin.nodes.recorder import Recorder

    overrides = [Parameter(name, value=value) for name, value in params.items()]
    return Recorder(f"pt_recorder_node_{os.getpid()}", context=ros_executor.context,
                    parameter_overrides=overrides)


def test_selects_pneumo_msgs_listed_and_regex_topics(tmp_path, ros_executor, ros_node,
                                                     ros_spin):
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    from pneumo_msgs.msg import ActuatorState

    prefix = f"/pt_recnode_{os.getpid()}"
    reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    best_effort = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
    publishers = {
        f"{prefix}/state": ros_node.create_publisher(ActuatorState, f"{prefix}/state", reliable),
        f"{prefix}/be_state": ros_node.create_publisher(ActuatorState, f"{prefix}/be_state",
                                                         best_effort),
        f"{prefix}/extra": ros_node.create_publisher(String, f"{prefix}/extra", reliable),
        f"{prefix}/re_thing": ros_node.create_publisher(String, f"{prefix}/re_thing", reliable),
    }
    ignored = ros_node.create_publisher(String, f"{prefix}/other", reliable)
    recorder = _recorder(ros_executor, output=str(tmp_path / "sel"),
                         topics=[f"{prefix}/extra"], include_regex=f"^{prefix}/re_",
                         discovery_period_s=0.05)
    ros_executor.add_node(recorder)
    try:
        wait_until(lambda: all(p.get_subscription_count() >= 1 for p in publishers.values()),
                   10.0, "the recorder's subscriptions", spin=ros_spin)
        for _ in range(5):
            for publisher in publishers.values():
                publisher.publish(publisher.msg_type())
            ignored.publish(String())
        wait_until(lambda: recorder.message_counts.get(f"{prefix}/state", 0) >= 5
                   and recorder.message_counts.get(f"{prefix}/extra", 0) >= 5
                   and recorder.message_counts.get(f"{prefix}/re_thing", 0) >= 5,
                   10.0, lambda: f"messages, have {recorder.message_counts}", spin=ros_spin)
        assert ignored.get_subscription_count() == 0
        metadata = recorder.close()
    finally:
        ros_executor.remove_node(recorder)
        recorder.destroy_node()
    topics = {t.name: t for t in metadata.topics}
    assert f"{prefix}/other" not in topics
    assert topics[f"{prefix}/extra"].type == "std_msgs/msg/String"
    assert topics[f"{prefix}/state"].offered_qos_profiles[0]["reliability"] == "reliable"
    assert topics[f"{prefix}/be_state"].offered_qos_profiles[0]["reliability"] == "best_effort"
    assert topics[f"{prefix}/state"].type_description_hash.startswith("RIHS01_")
    _, counts = read_rosbags(tmp_path / "sel")
    assert counts[f"{prefix}/state"] == ("pneumo_msgs/msg/ActuatorState", 5)
    assert counts[f"{prefix}/re_thing"] == ("std_msgs/msg/String", 5)


def test_parameter_ranges_are_enforced(tmp_path, ros_executor):
    """A bad parameter is one line naming it (NodeStartError, which node_main prints)."""
    from pneumo_twin.nodes.params import NodeStartError

    with pytest.raises(NodeStartError, match=r"^parameter flush_period_s = 1\.5: must be in"):
        _recorder(ros_executor, output=str(tmp_path / "a"), flush_period_s=1.5)
    with pytest.raises(NodeStartError, match="include_regex"):
        _recorder(ros_executor, output=str(tmp_path / "b"), include_regex="(")
    (tmp_path / "c").mkdir()
    (tmp_path / "c" / "x").write_text("")
    with pytest.raises(NodeStartError, match=str(tmp_path / "c")):
        _recorder(ros_executor, output=str(tmp_path / "c"))
