"""A publisher lost and back again, many times (a host whose link goes down and up): the
liveliness tracker logs each change through a real rclpy logger without raising."""
from __future__ import annotations

from types import SimpleNamespace

import pytest

pytestmark = pytest.mark.ros


def test_lost_and_back_alternating_logs_every_change():
    from rclpy.logging import get_logger

    from pneumo_twin.nodes.diagnostics import PublisherLiveness

    liveness = PublisherLiveness(get_logger("pneumo_test_liveness"), "unit m/u: draw publisher")
    alive = SimpleNamespace(alive_count=1, not_alive_count=0)
    lost = SimpleNamespace(alive_count=0, not_alive_count=1)
    ended = SimpleNamespace(alive_count=0, not_alive_count=0)
    assert liveness.update(alive) == "alive" and liveness.alive
    for _ in range(5):
        assert liveness.update(lost) == "lost" and liveness.lost
        assert liveness.update(lost) is None
        assert liveness.update(alive) == "alive" and not liveness.lost
    assert liveness.update(ended) == "ended" and liveness.ended and not liveness.lost
