"""What the twin's nodes share: plant-YAML parameters, parameter specs, diagnostics, clocks, main.

Offers:

- ``TwinNode``: the base class of every node of the twin (``DRAIN_ON_STOP``, ``finish``).
- ``Param``: one ROS parameter (name, default, description with unit and range, read-only),
  declared with a ``ParameterDescriptor`` by ``declare_params``; ``params_help`` renders a
  table of them for ``--help``.
- ``PLANT_PARAMS``, ``load_plant_selection``: the ``config`` / ``machine`` / ``unit``
  parameters and the plant section they select (one-line ``ConfigError`` otherwise).
- ``range_check_callback``: an ``add_on_set_parameters_callback`` that refuses read-only and
  out-of-range values with a reason.
- ``Diagnostics``: one ``diagnostic_msgs/DiagnosticStatus`` of a node, published on
  ``/diagnostics`` at ~1 Hz and at once on a change of level; its values end with the
  ``published:<topic>`` counts of the node's ``CountingPublisher`` s.
- ``CountingPublisher``: an rclpy publisher that counts what it publishes
  (``create_publisher(..., publisher_class=CountingPublisher)``), so that a recording can be
  checked against what the nodes sent; ``published_counts`` gathers a node's counts;
  ``wait_for_recorder`` holds a node until a recorder has matched its publishers (``node_main``
  does so when ``$PNEUMO_TWIN_RECORDER`` names one).
- ``ModelClock``: model time [s] of a node against its ROS clock (wall clock, or ``/clock``
  with ``use_sim_time``), and conversions to and from message stamps.
- ``make_executor``: the executor of the twin's processes (EventsExecutor by default).
- ``NodeStartError``; ``node_main``: the ``main()`` of every node executable (``--help``
  without touching the graph, one-line errors, SIGINT/SIGTERM handled so a node can publish
  its last messages).

Stamps are ROS time (nanoseconds since the UNIX epoch on the wall clock); each node's model time
is seconds since its own origin, the ROS time at which it started.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import threading
import time
from dataclasses import dataclass

from rclpy.node import Node
from rclpy.publisher import Publisher

from pneumo_twin.nodes.stop_signals import StopSignals

__all__ = ["TwinNode", "Param", "PLANT_PARAMS", "DIAGNOSTICS_PERIOD_PARAM", "LAG_LIMIT_PARAM",
           "RELATIVE_TOLERANCE_PARAM", "INJECT_DELAY_PARAM", "declare_params", "params_help",
           "load_plant_selection",
           "range_check_callback", "Diagnostics", "ModelClock", "NodeStartError", "node_main",
           "split_ros_args", "PlantSelection", "make_executor", "EXECUTOR_ENV",
           "CountingPublisher", "published_counts", "PUBLISHED_PREFIX", "wait_for_recorder",
           "RECORDER_ENV", "RECORDER_WAIT_TIMEOUT", "PublisherLiveness", "wait_for_delivery"]


class NodeStartError(ValueError):
    """A node cannot start: bad parameters or configuration (one line, no traceback)."""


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


@dataclass(frozen=True)
class Param:
    """One ROS parameter of a node.

    ``floats`` / ``integers`` give the allowed closed range; ``read_only`` marks a structural
    value (fixed for the life of the node).
    """

    name: str
    default: object
    description: str
    floats: tuple | None = None
    integers: tuple | None = None
    read_only: bool = True

    def descriptor(self):
        """The ``rcl_interfaces/ParameterDescriptor``."""
        from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

        descriptor = ParameterDescriptor(description=self.description,
                                         read_only=self.read_only)
        if self.floats is not None:
            descriptor.floating_point_range = [FloatingPointRange(
                from_value=float(self.floats[0]), to_value=float(self.floats[1]), step=0.0)]
        if self.integers is not None:
            descriptor.integer_range = [IntegerRange(
                from_value=int(self.integers[0]), to_value=int(self.integers[1]), step=1)]
        return descriptor

    def range_text(self):
        if self.floats is not None:
            return f"[{self.floats[0]:g}, {self.floats[1]:g}]"
        if self.integers is not None:
            return f"[{self.integers[0]}, {self.integers[1]}]"
        return ""


PLANT_PARAMS = (
    Param("config", "", "plant YAML file [path]; empty: the embedded default plant "
                        "(config/plant.yaml)"),
    Param("machine", "", "machine name in the plant; empty: the plant's first machine"),
)

DIAGNOSTICS_PERIOD_PARAM = Param("diagnostics_period", 1.0,
                                 "period of the /diagnostics status [s]", floats=(0.1, 60.0),
                                 read_only=False)
"""The ``/diagnostics`` period of every node."""

LAG_LIMIT_PARAM = Param("lag_limit", 5e-3, "lag or tick delay above which a tick is an "
                        "overrun [s]", floats=(1e-4, 1.0), read_only=False)
"""The overrun limit of a node with a real-time tick (``TickStats``)."""

RELATIVE_TOLERANCE_PARAM = Param("relative_tolerance", 1e-5,
                                 "integrator local error tolerance [-]", floats=(1e-9, 1e-2))
"""The unit models' integrator tolerance (actuator and machine nodes)."""

INJECT_DELAY_PARAM = Param("inject_delay", 0.0, "TESTING: busy-wait this long in every tick "
                           "[s] (provokes overruns)", floats=(0.0, 1.0), read_only=False)
"""A test's way to make a real-time tick overrun."""


def declare_params(node, params):
    """Declare ``params`` on ``node``; return ``{name: value}``.

    Raises
    ------
    NodeStartError
        For a value out of range or of the wrong type (the message names the parameter).
    """
    from rclpy.exceptions import (InvalidParameterTypeException,
                                  InvalidParameterValueException, ParameterException)

    values = {}
    for param in params:
        try:
            node.declare_parameter(param.name, param.default, param.descriptor())
        except InvalidParameterValueException:
            given = _override_value(node, param.name)
            raise NodeStartError(f"parameter {param.name} = {given!r}: must be in "
                                 f"{param.range_text()} ({param.description})") from None
        except InvalidParameterTypeException:
            raise NodeStartError(f"parameter {param.name}: must be of type "
                                 f"{type(param.default).__name__} ({param.description})") \
                from None
        except ParameterException as error:
            raise NodeStartError(f"parameter {param.name}: {error}") from None
        values[param.name] = node.get_parameter(param.name).value
    return values


def _override_value(node, name):
    override = getattr(node, "_parameter_overrides", {}).get(name)
    return override.value if override is not None else "?"


def params_help(params):
    """Text table of ``params`` for ``--help``."""
    lines = ["ROS parameters (--ros-args -p NAME:=VALUE, or --params-file FILE):"]
    for param in params:
        kind = type(param.default).__name__
        access = "read-only" if param.read_only else "settable at run time"
        default = param.default if param.default != "" else '""'
        lines.append(f"  {param.name} ({kind}, default {default}, {access}"
                     f"{', range ' + param.range_text() if param.range_text() else ''})")
        lines.append(f"      {param.description}")
    return "\n".join(lines)


def range_check_callback(params, extra_check=None):
    """An ``on_set_parameters`` callback refusing read-only or out-of-range values with a reason.

    ``extra_check(parameter) -> str | None`` may refuse more (the reason) for a parameter.
    """
    from rcl_interfaces.msg import SetParametersResult

    table = {param.name: param for param in params}

    def callback(parameters):
        for parameter in parameters:
            spec = table.get(parameter.name)
            if spec is None:
                continue
            value = parameter.value
            if spec.read_only:
                return SetParametersResult(successful=False,
                                           reason=f"{parameter.name} is read-only")
            bounds = spec.floats or spec.integers
            if bounds is not None:
                if isinstance(value, bool) or not isinstance(value, (int, float)) \
                        or not math.isfinite(value):
                    return SetParametersResult(successful=False, reason=(
                        f"{parameter.name} = {value!r}: must be a number in "
                        f"{spec.range_text()}"))
                if not bounds[0] <= value <= bounds[1]:
                    return SetParametersResult(successful=False, reason=(
                        f"{parameter.name} = {value!r}: must be in {spec.range_text()} "
                        f"({spec.description})"))
            if extra_check is not None:
                reason = extra_check(parameter)
                if reason:
                    return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    return callback


@dataclass(frozen=True)
class PlantSelection:
    """The plant section a node serves."""

    plant: object
    machine: object
    unit: object
    config_path: str
    config_dir: str


def load_plant_selection(config, machine_name="", unit_name=None):
    """Load the plant and select a machine (and unit).

    Parameters
    ----------
    config : str
        Plant YAML path; empty for the embedded default plant.
    machine_name : str
        Machine name; empty for the first machine.
    unit_name : str, optional
        Unit name (None: no unit selected; empty: refused, a unit must be named).

    Raises
    ------
    ConfigError
        The loader's problems, or an unknown machine or unit (one line each).
    """
    from pathlib import Path

    from pneumo_twin.config import ConfigError, default_config_path, load_plant

    try:
        path = Path(config) if config else default_config_path()
    except FileNotFoundError as error:
        raise ConfigError([str(error)]) from None
    plant = load_plant(path)
    machines = {machine.name: machine for machine in plant.machines}
    if machine_name:
        if machine_name not in machines:
            raise ConfigError([f"{path}: no machine named {machine_name!r}; the plant has: "
                               f"{', '.join(machines)}"])
        machine = machines[machine_name]
    else:
        machine = plant.machines[0]
    unit = None
    if unit_name is not None:
        units = {unit.name: unit for unit in machine.units}
        if unit_name not in units:
            what = f"no actuation unit named {unit_name!r}" if unit_name \
                else "parameter unit is required"
            raise ConfigError([f"{path}: {what}; machine {machine.name} has: "
                               f"{', '.join(units)}"])
        unit = units[unit_name]
    return PlantSelection(plant, machine, unit, str(path), str(path.resolve().parent))


PUBLISHED_PREFIX = "published:"
"""Key prefix of the diagnostics values ``published:<topic>``: messages the node published on
``<topic>`` so far, the status carrying it included for ``/diagnostics``."""


class CountingPublisher(Publisher):
    """An rclpy publisher that counts the messages it publishes (``published``).

    Pass it as ``node.create_publisher(..., publisher_class=CountingPublisher)``; everything
    else is the rclpy ``Publisher``.
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.published = 0

    def publish(self, msg):
        super().publish(msg)
        self.published += 1


def published_counts(node, pending=None):
    """``{"published:<topic>": count}`` over the ``CountingPublisher`` s of ``node``.

    ``pending``: a publisher about to publish one more message, counted with it.
    """
    counts = {}
    for publisher in node.publishers:
        if isinstance(publisher, CountingPublisher):
            key = PUBLISHED_PREFIX + publisher.topic_name
            counts[key] = counts.get(key, 0) + publisher.published + (publisher is pending)
    return counts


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


class PublisherLiveness:
    """Liveliness of the one publisher of a subscribed topic, from QoS liveliness events.

    ``alive`` is None before the publisher is seen, True while it is alive and False once it
    is gone; ``ended`` tells how it went. DDS counts a writer whose lease expired (a killed or
    hung process) in ``not_alive_count``, and one deleted by its node (a clean stop) in
    neither count, so a clean stop is ``ended`` and a lost writer is not. A writer once lost
    stays lost (not ended) until it is alive again, also when discovery forgets it later.
    """

    def __init__(self, logger=None, label=""):
        self.alive = None
        self.ended = False
        self.logger = logger
        self.label = label

    @property
    def lost(self):
        """True when the publisher went away without a clean stop."""
        return self.alive is False and not self.ended

    def seen(self):
        """A message arrived: the publisher is alive, even if its first event was missed."""
        if self.alive is None:
            self.alive = True

    def update(self, info):
        """Apply a ``QoSLivelinessChangedInfo``; return ``"alive"``, ``"lost"`` or ``"ended"``
        when the state changed, else None. With a logger, log the change (``label``: which
        publisher): ERROR when lost, INFO when ended or back."""
        if info.alive_count > 0:
            if self.alive is True:
                return None
            first = self.alive is None
            self.alive, self.ended = True, False
            if not first:
                self._log("info", "back (liveliness)")
            return "alive"
        if self.alive is False:
            return None
        self.ended = info.not_alive_count == 0 and self.alive is True
        self.alive = False
        if self.ended:
            self._log("info", "ended (node stopped)")
            return "ended"
        self._log("error", "lost (liveliness)")
        return "lost"

    def _log(self, level, what):
        # one call site per severity: rclpy refuses a call site whose severity changes
        if self.logger is None:
            return
        if level == "error":
            self.logger.error(f"{self.label} {what}")
        else:
            self.logger.info(f"{self.label} {what}")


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


class Diagnostics:
    """The ``DiagnosticStatus`` of one node on ``/diagnostics``.

    Parameters
    ----------
    node : rclpy.node.Node
    name : str
        Status name, e.g. ``pneumo_twin/machine_1/unit_a/actuator``.
    hardware_id : str
        What the status is about (the unit, machine or compressor name).
    period : float
        Publishing period [s] (~1 Hz).
    collect : callable
        ``collect() -> (level, message, {key: value})`` called before each publication;
        level is ``"OK"``, ``"WARN"`` or ``"ERROR"``. The published values are followed by
        the node's ``published:<topic>`` counts (:func:`published_counts`).
    """

    LEVELS = {"OK": 0, "WARN": 1, "ERROR": 2, "STALE": 3}

    def __init__(self, node, name, hardware_id, period, collect):
        from diagnostic_msgs.msg import DiagnosticArray

        from pneumo_twin.nodes.interface import DIAGNOSTICS_QOS, DIAGNOSTICS_TOPIC

        self.node = node
        self.name = name
        self.hardware_id = hardware_id
        self.collect = collect
        self._array_type = DiagnosticArray
        self._publisher = node.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC,
                                                DIAGNOSTICS_QOS,
                                                publisher_class=CountingPublisher)
        self._timer = node.create_timer(period, self.publish)
        self._last_level = None

    def set_period(self, period):
        """Change the publishing period [s]."""
        self._timer.cancel()
        self.node.destroy_timer(self._timer)
        self._timer = self.node.create_timer(period, self.publish)

    def publish(self):
        """Publish the current status now."""
        from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

        level, message, values = self.collect()
        values = {**values, **published_counts(self.node, pending=self._publisher)}
        status = DiagnosticStatus(level=bytes([self.LEVELS[level]]), name=self.name,
                                  message=message, hardware_id=self.hardware_id,
                                  values=[KeyValue(key=str(k), value=_text(v))
                                          for k, v in values.items()])
        array = self._array_type()
        array.header.stamp = self.node.get_clock().now().to_msg()
        array.status = [status]
        self._publisher.publish(array)
        self._last_level = level

    def flush(self, timeout=1.0):
        """Publish the status now and wait up to ``timeout`` [s] for its delivery (0: no wait)."""
        from rclpy.duration import Duration

        self.publish()
        if timeout > 0:
            self._publisher.wait_for_all_acked(Duration(seconds=timeout))

    def publish_if_changed(self):
        """Publish at once when the level differs from the last published one."""
        level, _, _ = self.collect()
        if level != self._last_level:
            self.publish()


def _text(value):
    if isinstance(value, float):
        return repr(value)
    return str(value)


class ModelClock:
    """Model time of a node [s] against its ROS clock.

    The origin is the ROS time of the first valid reading (with ``use_sim_time``, the first
    ``/clock`` message; until then ``started`` is False): at construction, or with
    ``start=False`` at the first call of ``now()``.
    """

    def __init__(self, node, start=True):
        self.clock = node.get_clock()
        self.origin_ns = None
        if start:
            self.now()

    @property
    def started(self):
        return self.origin_ns is not None

    def now_ns(self):
        """ROS time now [ns]."""
        return self.clock.now().nanoseconds

    def now(self):
        """Model time now [s], or None before the clock runs."""
        ns = self.now_ns()
        if self.origin_ns is None:
            if ns <= 0:
                return None
            self.origin_ns = ns
        return (ns - self.origin_ns) * 1e-9

    def to_model(self, stamp):
        """Model time [s] of a ``builtin_interfaces/Time`` stamp."""
        ns = stamp.sec * 1_000_000_000 + stamp.nanosec
        return (ns - (self.origin_ns or 0)) * 1e-9

    def to_stamp(self, model_time, msg=None):
        """``builtin_interfaces/Time`` of a model time [s] (filled into ``msg`` if given)."""
        from builtin_interfaces.msg import Time

        ns = (self.origin_ns or 0) + int(round(model_time * 1e9))
        msg = msg if msg is not None else Time()
        msg.sec, msg.nanosec = divmod(ns, 1_000_000_000)
        return msg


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
