"""Model time of a node against its ROS clock.

Offers: ModelClock (wall clock, or ``/clock`` with ``use_sim_time``; conversions to and from
message stamps).

Stamps are ROS time (nanoseconds since the UNIX epoch on the wall clock); each node's model time
is seconds since its own origin, the ROS time at which it started.
"""

from __future__ import annotations




__all__ = ["ModelClock"]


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
