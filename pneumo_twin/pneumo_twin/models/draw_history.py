"""The received history of one unit's cumulative supply draw, as its distribution delivers it.

A unit publishes samples of its CUMULATIVE supply-port mass; its distribution keeps them as a
piecewise-linear history m_j(t) and asks, block by block, for the mass to have delivered at the
block times (``target``): interpolated inside the history, extrapolated with the unit's last
flow for at most ``extrapolation_limit`` past its last sample (a late or lost message), and
nothing more once the unit's publisher is gone. The mass drawn before the first sample this
history received (discovery matched late, or the distribution restarted) is ``unseen_mass``:
the network never saw it happen, so it is not pushed through the pipes afterwards. Plain
Python (tested without ROS).

Offers: DrawHistory.
"""

from __future__ import annotations

from collections import deque

import numpy as np

__all__ = ["DrawHistory"]


class DrawHistory:
    """Received cumulative-mass history of one unit (model time of the distribution node)."""

    def __init__(self, name: str, liveness) -> None:
        self.name = name
        self.times = deque()
        self.masses = deque()
        self.flow = 0.0          # last known mean flow [kg/s]
        self.messages = 0
        self.liveness = liveness  # .alive: None before seen, True alive, False gone
        self.unseen_mass = 0.0   # drawn before the first sample received [kg]

    @property
    def alive(self):
        """None before the draw publisher is seen, True while alive, False once gone."""
        return self.liveness.alive

    def add(self, times, masses) -> None:
        for t, m in zip(times, masses):
            if self.times and t <= self.times[-1]:
                continue
            if self.times:
                self.flow = (m - self.masses[-1]) / (t - self.times[-1])
            else:
                # What the unit drew before this node received it (discovery matched late,
                # or this node restarted) never went through the network: pushed through
                # now, it would be a burst at the choked limit that empties the supply pipe.
                # It counts as delivered; the history starts here.
                self.unseen_mass = float(m)
            self.times.append(t)
            self.masses.append(m)

    def trim(self, before: float) -> None:
        """Forget the samples before ``before`` [s] but the last one of them."""
        while len(self.times) > 2 and self.times[1] < before:
            self.times.popleft()
            self.masses.popleft()

    @property
    def last(self):
        return (self.times[-1], self.masses[-1]) if self.times else (None, 0.0)

    def target(self, grid: np.ndarray, extrapolation_limit: float) -> np.ndarray:
        """Cumulative mass to have delivered at the times ``grid`` [kg]."""
        if not self.times:
            return np.zeros(len(grid))
        times, masses = np.asarray(self.times), np.asarray(self.masses) - self.unseen_mass
        values = np.interp(grid, times, masses)
        last_time, last_mass = times[-1], masses[-1]
        if self.alive is not False:
            ahead = np.clip(grid - last_time, 0.0, extrapolation_limit)
            values = np.where(grid > last_time, last_mass + self.flow * ahead, values)
        return values
