"""How a node of the twin runs: its base class, executor, start-up waits and ``main()``.

Offers:

- ``TwinNode``: the base class of every node of the twin (``DRAIN_ON_STOP``, ``finish``).
- ``make_executor`` (``EXECUTOR_ENV``): the executor of the twin's processes (EventsExecutor
  by default).
- ``wait_for_recorder`` (``RECORDER_ENV``, ``RECORDER_WAIT_TIMEOUT``): hold a node until a
  recorder has matched its publishers (``node_main`` does so when ``$PNEUMO_TWIN_RECORDER``
  names one); ``wait_for_delivery``: until its subscribers acknowledged its last messages.
- ``node_main``, ``split_ros_args``: the ``main()`` of every node executable (``--help``
  without touching the graph, one-line errors, SIGINT/SIGTERM handled so a node can publish
  its last messages, and a stop in bounded time: ``stop_signals``).
"""

from __future__ import annotations

import argparse
import os
import sys
import threading
import time

from rclpy.node import Node

from pneumo_twin.nodes.diagnostics import CountingPublisher
from pneumo_twin.nodes.params import NodeStartError, params_help
from pneumo_twin.nodes.stop_signals import StopSignals

__all__ = ["TwinNode", "RECORDER_ENV", "RECORDER_WAIT_TIMEOUT", "wait_for_recorder",
           "wait_for_delivery", "EXECUTOR_ENV", "make_executor", "split_ros_args", "node_main"]


class TwinNode(Node):
    """Base class of the twin's nodes: what ``node_main`` does with a node when it stops.

    After SIGINT/SIGTERM the executor goes on taking messages for ``DRAIN_ON_STOP`` seconds
    (the peers' last messages), then ``finish(timeout)`` publishes the node's last messages and
    waits up to ``timeout`` [s] for their delivery, then the node is destroyed.
    """

    DRAIN_ON_STOP = 0.0
    """[s] of messages still taken after SIGINT/SIGTERM."""

    def finish(self, timeout: float = 1.0) -> None:
        """Publish the node's last messages (none by default)."""


RECORDER_ENV = "PNEUMO_TWIN_RECORDER"
"""Environment variable naming the recorder node a node waits for before it publishes
(``node_main``); set by ``pneumo-twin plant --record`` for its node processes."""


RECORDER_WAIT_TIMEOUT = 10.0
"""Longest wait for the recorder's subscriptions [s] (DDS discovery); then the node goes on."""


def wait_for_recorder(node, recorder, timeout=RECORDER_WAIT_TIMEOUT, stop=None):
    """Wait until the recorder node ``recorder`` matched every ``CountingPublisher`` of ``node``.

    A volatile topic's messages published before a subscriber matched are not delivered to
    it; a node that waits for this before its first message is recorded whole. The recorder
    (``nodes/recorder.py``) subscribes from its node ``<recorder>_tap`` once it sees the topic.

    Returns
    -------
    list of str
        The topics still not matched after ``timeout`` [s] (or when ``stop`` is set); empty
        when all are.
    """
    tap = f"{recorder}_tap"
    publishers = [p for p in node.publishers if isinstance(p, CountingPublisher)]
    deadline = time.monotonic() + timeout

    def matched(publisher):
        subscribers = node.get_subscriptions_info_by_topic(publisher.topic_name)
        return (any(info.node_name == tap for info in subscribers)
                and publisher.get_subscription_count() >= len(subscribers))

    while True:
        missing = sorted({p.topic_name for p in publishers if not matched(p)})
        if not missing or time.monotonic() > deadline or (stop is not None and stop.is_set()):
            return missing
        time.sleep(0.01)


def wait_for_delivery(nodes, timeout):
    """Wait until every subscriber acknowledged what the publishers of ``nodes`` sent, up to
    ``timeout`` [s] in all (before a process exits: its last messages are not lost)."""
    from rclpy.duration import Duration

    deadline = time.monotonic() + timeout
    for node in nodes:
        for publisher in node.publishers:
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            if not publisher.wait_for_all_acked(Duration(seconds=left)):
                return False
    return True


EXECUTOR_ENV = "PNEUMO_TWIN_EXECUTOR"


def make_executor(context=None):
    """The executor of the twin's processes.

    ``rclpy.experimental.EventsExecutor`` (about half the CPU of the SingleThreadedExecutor
    per actuator node at 100 Hz, measured), unless ``$PNEUMO_TWIN_EXECUTOR`` is ``single``
    or ``multi`` (Single/MultiThreadedExecutor) or the EventsExecutor is not available.
    """
    from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor

    choice = os.environ.get(EXECUTOR_ENV, "events").strip().lower()
    if choice == "multi":
        return MultiThreadedExecutor(context=context)
    if choice != "single":
        try:
            from rclpy.experimental import EventsExecutor
        except ImportError:
            pass
        else:
            return EventsExecutor(context=context)
    return SingleThreadedExecutor(context=context)


def split_ros_args(argv):
    """``(own_args, ros_args)``: the arguments before and from ``--ros-args`` on."""
    argv = list(argv)
    if "--ros-args" in argv:
        index = argv.index("--ros-args")
        return argv[:index], argv[index:]
    return argv, []


def node_main(prog, description, params, factory, argv=None):
    """The ``main()`` of a node executable.

    Parameters
    ----------
    prog : str
        Executable name.
    description : str
        One paragraph for ``--help``.
    params : sequence of Param
        Shown by ``--help``.
    factory : callable
        ``factory() -> TwinNode``, or a list of them composed in this process (a machine's
        nodes, as a ROS 2 component container holds them), called after ``rclpy.init``;
        raises ``NodeStartError``, ``ConfigError`` or ``DomainError`` for a node that cannot
        start.
    argv : list of str, optional
        Default ``sys.argv[1:]``.

    Returns
    -------
    int
        0 after a clean stop (SIGINT/SIGTERM), 2 when the node refused to start.

    Notes
    -----
    With ``$PNEUMO_TWIN_RECORDER`` set, first waits (at most ``RECORDER_WAIT_TIMEOUT``) until
    that recorder matched the node's publishers (``wait_for_recorder``), so that the recording
    holds every message of the node.
    Prints ``READY`` on stdout once the node is built. SIGINT and SIGTERM stop the spin loop;
    a node with ``DRAIN_ON_STOP`` [s] goes on taking messages that long (the last draws of
    peers stopping at the same time), then its ``finish()`` (if any) publishes its last
    messages before ``destroy_node()`` and ``try_shutdown()``. A stop that hangs ends the
    process in bounded time (``stop_signals``: status 3 ``STOP_DEADLINE`` after the signal,
    or status 1 with every thread's traceback when the hang holds the GIL).
    """
    argv = sys.argv[1:] if argv is None else list(argv)
    own, _ = split_ros_args(argv)
    parser = argparse.ArgumentParser(prog=prog, description=description,
                                     epilog=params_help(params),
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.parse_args(own)

    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions

    from pneumo_twin.errors import ConfigError, DomainError, SimulationError
    from pneumo_twin.records import RecordError

    stop = threading.Event()
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    signals = StopSignals(stop, prog).install()
    nodes = []
    try:
        try:
            built = factory()
        except (NodeStartError, ConfigError, DomainError, SimulationError,
                RecordError) as error:
            for line in str(error).splitlines() or [type(error).__name__]:
                print(f"{prog}: error: {line}", file=sys.stderr)
            return 2
        nodes = list(built) if isinstance(built, (list, tuple)) else [built]
        executor = make_executor()
        for node in nodes:
            executor.add_node(node)
        recorder = os.environ.get(RECORDER_ENV, "")
        if recorder:
            deadline = time.monotonic() + RECORDER_WAIT_TIMEOUT
            missing = []
            for node in nodes:
                missing += wait_for_recorder(node, recorder,
                                             max(0.0, deadline - time.monotonic()), stop=stop)
            if missing and not stop.is_set():
                print(f"{prog}: warning: recorder {recorder} has not subscribed within "
                      f"{RECORDER_WAIT_TIMEOUT:g} s to {', '.join(missing)}; publishing "
                      "unrecorded", file=sys.stderr, flush=True)
        print("READY", flush=True)
        try:
            while not stop.is_set() and rclpy.ok():
                executor.spin_once(timeout_sec=0.1)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        drain = max(node.DRAIN_ON_STOP for node in nodes)
        end = time.monotonic() + drain
        while time.monotonic() < end and rclpy.ok():
            executor.spin_once(timeout_sec=0.02)
        for node in nodes:
            if rclpy.ok():
                node.finish()
        for node in nodes:
            executor.remove_node(node)
        executor.shutdown(timeout_sec=1.0)
        return 0
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
        signals.restore()
