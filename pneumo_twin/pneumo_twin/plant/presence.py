"""Which units of the configuration a consumer (the compressor) has not seen.

A plant split over several computers can come up in part: a host not started, on another ROS
domain, or behind a network that does not carry DDS discovery. Its units then never appear,
and a compressor that only waits for them serves the rest silently. ``UnitPresence`` tells
which units have not been seen since the consumer started, once a grace period has passed
(the time the other hosts need to start and be discovered).

Offers: UnitPresence.
"""

from __future__ import annotations

import math

__all__ = ["UnitPresence"]


class UnitPresence:
    """Units expected by the configuration, and which of them have been seen.

    Parameters
    ----------
    keys : sequence of (str, str)
        ``(machine, unit)`` of every unit of the configuration (their order is kept).
    grace_period : float
        Time after ``start`` before an unseen unit counts as missing [s]; > 0.
    start : float
        Time the consumer started [s], on the clock later passed to :meth:`missing`
        (a monotonic clock: a wall-clock step must not shorten the grace period).

    Raises
    ------
    ValueError
        For a grace period that is not a positive finite number.
    """

    def __init__(self, keys, grace_period, start):
        if not (isinstance(grace_period, (int, float)) and math.isfinite(grace_period)
                and grace_period > 0):
            raise ValueError(f"grace_period = {grace_period!r}: must be > 0 [s]")
        self.keys = list(keys)
        self.grace_period = float(grace_period)
        self.start = float(start)
        self._seen = set()

    def seen(self, key):
        """A message or an endpoint of unit ``key`` was seen (once is enough)."""
        self._seen.add(key)

    def missing(self, now):
        """The units never seen, once ``now - start >= grace_period`` [s]; before that, none.

        Returns
        -------
        list of (str, str)
            In configuration order.
        """
        if now - self.start < self.grace_period:
            return []
        return [key for key in self.keys if key not in self._seen]
