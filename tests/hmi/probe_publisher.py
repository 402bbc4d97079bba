"""The latency test's probe: a publisher process stamping each message as it publishes it.

    python probe_publisher.py TOPIC SECONDS

Publishes ``pneumo_msgs/ActuatorState`` on TOPIC (the twin's state QoS); once a subscriber
(the bridge) has matched, prints ``MATCHED`` and publishes at 100 Hz for SECONDS, each
message's ``header.stamp`` taken just before its ``publish``. In a process of its own, so
nothing of the test or of the twin delays the publication after the stamp.
"""
import sys
import time

import rclpy
from pneumo_msgs.msg import ActuatorState

from pneumo_twin.nodes import interface


def main(topic, seconds):
    rclpy.init()
    node = rclpy.create_node("hmi_test_probe")
    publisher = node.create_publisher(ActuatorState, topic, interface.STATE_QOS)
    deadline = time.monotonic() + 60
    while publisher.get_subscription_count() == 0:
        if time.monotonic() > deadline:
            raise SystemExit(f"no subscriber to {topic} within 60 s")
        time.sleep(0.01)
    print("MATCHED", flush=True)
    clock = node.get_clock()
    end = time.monotonic() + seconds
    next_publication = time.monotonic()
    while time.monotonic() < end:
        msg = ActuatorState()
        msg.header.stamp = clock.now().to_msg()
        publisher.publish(msg)
        next_publication += 0.01
        time.sleep(max(0.0, next_publication - time.monotonic()))
    time.sleep(0.5)               # the last messages delivered before the publisher goes
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == "__main__":
    main(sys.argv[1], float(sys.argv[2]))
