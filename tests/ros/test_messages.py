"""Every pneumo_msgs message type crosses DDS between two OS processes intact."""
from __future__ import annotations

import os

import pytest

from msgfill import diff, fill, interface_types, is_default_scalar, leaves, message_class
from rosproc import DISCOVERY_TIMEOUT, RosProcess, wait_until

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(90)]


@pytest.fixture(scope="module")
def msg_types() -> list[str]:
    types = interface_types("pneumo_msgs")
    assert types, "pneumo_msgs installs no message"
    return types


def test_module_exposes_every_indexed_type(msg_types: list[str]) -> None:
    import pneumo_msgs.msg

    indexed = {t.rsplit("/", 1)[1] for t in msg_types}
    in_module = {
        name for name, obj in vars(pneumo_msgs.msg).items()
        if isinstance(obj, type) and hasattr(obj, "get_fields_and_field_types")
    }
    assert indexed == in_module


def test_fill_sets_every_leaf_to_a_non_default_value(msg_types: list[str]) -> None:
    for t in msg_types:
        msg = fill(message_class(t))
        values = list(leaves(msg))
        assert values, f"{t} has no fields"
        defaults = [path for path, v in values if is_default_scalar(v)]
        assert not defaults, f"{t}: fields left at their default: {defaults}"
        assert not list(diff(msg, fill(message_class(t)))), f"{t}: fill() is not deterministic"


def test_every_message_type_crosses_processes(ros_node, ros_spin, ros_env, msg_types) -> None:
    from publish_all import QOS, topic_of

    prefix = f"/pt_test_{os.getpid()}"
    received: dict[str, list] = {t: [] for t in msg_types}
    subs = {
        t: ros_node.create_subscription(
            message_class(t), topic_of(prefix, t), received[t].append, QOS
        )
        for t in msg_types
    }

    helper = RosProcess("publish_all.py", ["--prefix", prefix, *msg_types], ros_env)
    try:
        helper.expect_line("READY", timeout=20)  # interpreter + rclpy start-up
        wait_until(
            lambda: all(s.get_publisher_count() >= 1 for s in subs.values()),
            DISCOVERY_TIMEOUT, "the helper's publishers to match", spin=ros_spin,
        )
        helper.expect_line("MATCHED", timeout=DISCOVERY_TIMEOUT)
        wait_until(
            lambda: all(received.values()), DISCOVERY_TIMEOUT,
            lambda: "one message of each type; missing "
                    f"{[t for t, r in received.items() if not r]}",
            spin=ros_spin,
        )
        assert helper.finish() == 0, helper.describe()
    finally:
        helper.kill()

    for t in msg_types:
        assert len(received[t]) == 1, f"{t}: {len(received[t])} messages"
        mismatches = list(diff(received[t][0], fill(message_class(t))))
        assert not mismatches, f"{t} changed in transit: {mismatches}"
