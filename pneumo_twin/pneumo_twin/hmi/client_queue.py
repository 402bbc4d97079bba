"""The bounded outgoing queue of one WebSocket client.

The producer (the ROS callback thread) never waits: when the queue is full the oldest message
is dropped and counted, so a client that reads slowly, or not at all, loses messages instead of
slowing the twin. The consumer is the client's writer task on the server's event loop.

Offers: ClientQueue.
"""

from __future__ import annotations

import threading
from collections import deque

__all__ = ["ClientQueue"]


class ClientQueue:
    """A thread-safe FIFO of at most ``capacity`` items that drops its oldest item when full.

    Parameters
    ----------
    capacity : int
        Largest number of queued items [messages], >= 1.

    Attributes
    ----------
    enqueued, dropped, taken : int
        Items put, dropped (oldest first, when full) and taken so far; at any time
        ``enqueued == dropped + taken + len(queue)``.
    """

    def __init__(self, capacity):
        capacity = int(capacity)
        if capacity < 1:
            raise ValueError(f"queue capacity = {capacity}: must be >= 1 [messages]")
        self.capacity = capacity
        self._items = deque()
        self._lock = threading.Lock()
        self.enqueued = 0
        self.dropped = 0
        self.taken = 0

    def __len__(self):
        return len(self._items)

    def put(self, item):
        """Append ``item``; drop the oldest first when full.

        Returns
        -------
        bool
            True when the queue was empty before (the consumer may be waiting: wake it).
        """
        with self._lock:
            items = self._items
            was_empty = not items
            if len(items) >= self.capacity:
                items.popleft()
                self.dropped += 1
            items.append(item)
            self.enqueued += 1
        return was_empty

    def take(self):
        """The oldest item, removed, or None when empty."""
        with self._lock:
            if not self._items:
                return None
            self.taken += 1
            return self._items.popleft()
