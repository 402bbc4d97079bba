"""The distribution's history of a unit's cumulative draw (models/draw_history.py, no ROS):
what the network is told to deliver, block by block, from SupplyDraw samples that may be late,
lost or first seen late."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

SAMPLE = 2e-3                     # [s]


def _history(alive=None):
    from pneumo_twin.models.draw_history import DrawHistory

    return DrawHistory("unit_b", SimpleNamespace(alive=alive))


def _samples(start, count, flow, mass0):
    times = start + SAMPLE * np.arange(count)
    return times, mass0 + flow * (times - start)


def test_target_follows_the_samples_and_delivers_their_whole_mass():
    draw = _history()
    draw.add(*_samples(0.0, 10, 0.0, 0.0))                  # at rest before the first command
    draw.add(*_samples(0.02, 10, 0.01, 0.0))                # 10 g/s
    draw.add(*_samples(0.06, 10, 0.01, 0.01 * 0.04))        # one message lost in between
    grid = np.arange(0.0, 0.0781, SAMPLE)
    target = draw.target(grid, extrapolation_limit=0.02)
    assert draw.unseen_mass == 0.0
    assert target[-1] == pytest.approx(0.01 * 0.058)
    assert np.all(np.diff(target) >= -1e-15)                # a lost message only smears it
    assert np.max(np.diff(target)) / SAMPLE == pytest.approx(0.01)


def test_mass_drawn_before_the_first_sample_is_not_pushed_through_the_network():
    draw = _history()
    drawn_unseen = 4.96e-3       # the unit cycled 2.4 s before this node matched it
    draw.add(*_samples(2.448, 10, 0.002, drawn_unseen))
    assert draw.unseen_mass == pytest.approx(drawn_unseen)
    grid = np.arange(2.0, 2.467, SAMPLE)
    target = draw.target(grid, extrapolation_limit=0.02)
    # nothing owed before the history starts, then the unit's own flow
    assert np.all(target[grid < 2.448] == 0.0)
    np.testing.assert_allclose(np.diff(target[grid >= 2.448]) / SAMPLE, 0.002, rtol=1e-9)
    assert draw.last[1] == pytest.approx(drawn_unseen + 0.002 * 9 * SAMPLE)


def test_a_gone_publisher_is_not_extrapolated():
    """Once the unit's publisher is gone (killed), its history is held at the last sample:
    no more mass is asked of the network than it reported."""
    grid = np.arange(0.0, 0.05, SAMPLE)
    for alive, expected in ((True, 0.02 * 0.01 + 0.01 * 0.02), (False, 0.02 * 0.01)):
        draw = _history(alive=alive)
        draw.add(*_samples(0.0, 11, 0.01, 0.0))         # 10 g/s up to 0.02 s
        target = draw.target(grid, extrapolation_limit=0.02)
        assert target[-1] == pytest.approx(expected)
