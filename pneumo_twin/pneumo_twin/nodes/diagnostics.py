"""What the twin's nodes report and publish: diagnostics, counted publishers, peer liveness.

Offers:

- ``Diagnostics``: one ``diagnostic_msgs/DiagnosticStatus`` of a node, published on
  ``/diagnostics`` at ~1 Hz and at once on a change of level; its values end with the
  ``published:<topic>`` counts (``PUBLISHED_PREFIX``) of the node's ``CountingPublisher`` s.
- ``CountingPublisher``: an rclpy publisher that counts what it publishes
  (``create_publisher(..., publisher_class=CountingPublisher)``), so that a recording can be
  checked against what the nodes sent; ``published_counts`` gathers a node's counts.
- ``PublisherLiveness``: the liveliness of the one publisher of a subscribed topic, from QoS
  liveliness events (a lost peer against one that stopped cleanly).
"""

from __future__ import annotations


from rclpy.publisher import Publisher


__all__ = ["PUBLISHED_PREFIX", "CountingPublisher", "published_counts", "PublisherLiveness",
           "Diagnostics"]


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
